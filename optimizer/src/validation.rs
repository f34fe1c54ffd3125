//! Validation of a design point by stepping its FMU against an independent continuous-time closed-loop computation.
