//! Per-channel controller design for maximum bandwidth under ||S|| <= 2, with MIMO and sampled-data evaluation.
