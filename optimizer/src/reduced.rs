//! The reduced modal model (the plant): retained modes, B and C at actuator/sensor points, decoupling T_u and T_y, and G(s).
