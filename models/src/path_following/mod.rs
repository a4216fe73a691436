//! Chapter 5: model predictive path following with an augmented path state.
