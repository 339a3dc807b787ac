//! The Simulation and its cycle: neighbour search, contact buckets, gather, integration, energy, checkpoints.
