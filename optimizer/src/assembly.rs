//! Assembly of element matrices into faer sparse K and M, with the sparsity pattern computed once per mesh topology.
