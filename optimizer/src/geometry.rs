//! Closed-form geometry of the ribbed stage: solid layout, exact mass, centre of mass, inertia tensor.
