"""jaw_inverse: the inverse-dynamics tracking controller and its box-constrained QP solvers."""
