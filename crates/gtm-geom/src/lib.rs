//! Shapes, contact geometry and neighbour search (parry3d-f64 BVH broad phase or cell grid, behind a Verlet skin).
