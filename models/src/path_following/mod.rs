//! Chapter 5: model predictive path following with an augmented path state.

use crate::scenario::Case;

/// This chapter's closed-loop runs (none yet: the chapter's models are being written).
pub fn cases() -> Vec<Case> {
    Vec::new()
}
