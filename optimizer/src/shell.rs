//! The MITC4 shell element (Dvorkin-Bathe assumed transverse shear) with an enhanced membrane, drilling stiffness and consistent mass.
