//! Sparse generalized symmetric eigen-solver: shift-invert block Lanczos on a sparse Cholesky of K - sigma M, with symbolic/numeric split and warm starts.
