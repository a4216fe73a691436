//! Chapter 6: the torque-minimising planar 3R arm (Newton-Euler and Lagrangian models).

use crate::scenario::Case;

/// This chapter's closed-loop runs (none yet: the chapter's models are being written).
pub fn cases() -> Vec<Case> {
    Vec::new()
}
