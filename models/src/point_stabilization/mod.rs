//! Chapter 3: point stabilisation of the holonomic robot without terminal ingredients.
