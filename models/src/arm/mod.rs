//! Chapter 6: the torque-minimising planar 3R arm (Newton-Euler and Lagrangian models).
