//! Actuator and sensor placement from modal gramians (paper eqs. 3-5), with a certified convex bound.
