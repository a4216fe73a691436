//! Chapter 4: acceleration-constrained regulation with an admissible set from the theory of barriers.

use crate::scenario::Case;

/// This chapter's closed-loop runs (none yet: the chapter's models are being written).
pub fn cases() -> Vec<Case> {
    Vec::new()
}
