//! Leapfrog integration, local damping, critical time step, density scaling, wall motion and servo.
