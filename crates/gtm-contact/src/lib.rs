//! Contact laws as pure kernels: linear, linear parallel bond, flat joint.
