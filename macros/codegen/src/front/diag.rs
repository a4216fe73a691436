//! Collecting errors: every stage pushes what it finds and keeps going, so that a model's
//! errors are all reported at once.

use std::collections::HashSet;

use quote::ToTokens;

use super::ast::At;

/// The errors found so far, in the order they were found.
#[derive(Default)]
pub struct Diagnostics {
    errors: Vec<syn::Error>,
    /// `(address of the syn node, message)` of errors reported with [`Diagnostics::once`]:
    /// an unrolled loop or a helper called many times meets the same error again and again,
    /// and it must be reported once.
    seen: HashSet<(usize, String)>,
}

impl Diagnostics {
    /// No errors yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Records an error spanned at `at` (the whole source range of the node).
    pub fn error(&mut self, at: &dyn ToTokens, message: impl Into<String>) {
        self.errors
            .push(syn::Error::new_spanned(at, message.into()));
    }

    /// Records an error unless the same message was already reported at the same node.
    pub fn once(&mut self, at: At<'_>, message: impl Into<String>) {
        let message = message.into();
        let key = (at as *const dyn ToTokens).cast::<()>() as usize;
        if self.seen.insert((key, message.clone())) {
            self.errors.push(syn::Error::new_spanned(at, message));
        }
    }

    /// Records an already built error.
    pub fn push(&mut self, error: syn::Error) {
        self.errors.push(error);
    }

    /// Whether any error was recorded.
    pub fn has_errors(&self) -> bool {
        !self.errors.is_empty()
    }

    /// Number of errors recorded.
    pub fn len(&self) -> usize {
        self.errors.len()
    }

    /// Whether no error was recorded.
    pub fn is_empty(&self) -> bool {
        self.errors.is_empty()
    }

    /// All errors combined into one (`None` if there are none).
    pub fn into_error(self) -> Option<syn::Error> {
        let mut iter = self.errors.into_iter();
        let mut first = iter.next()?;
        for e in iter {
            first.combine(e);
        }
        Some(first)
    }
}
