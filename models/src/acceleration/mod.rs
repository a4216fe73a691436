//! Chapter 4: acceleration-constrained regulation with an admissible set from the theory of barriers.
