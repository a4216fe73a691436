//! Chapter 3: point stabilisation of the holonomic robot without terminal ingredients.

use crate::scenario::Case;

/// This chapter's closed-loop runs (none yet: the chapter's models are being written).
pub fn cases() -> Vec<Case> {
    Vec::new()
}
