//! Structured shell mesh of the stage that morphs with theta_p (node lines at every rib face and centre line).
