# YADE side of the bonded-packing step comparison (docs/performance.md).
#
# The same packing as gtm's `lab_step/csv_fj1x1` benchmark: the 36,500-sphere box packing that
# the benchmark writes to target/bench-data/box_36500.csv (x,y,z,r in metres; run
# `cargo xtask bench csv_fj1x1` once to write it). Every pair whose gap is below 0.02 x the mean
# radius is bonded (CohFrictMat, cohesive bonds with moment transfer, strong enough not to break);
# the other candidates are frictional. No walls, no gravity, local damping 0.7, time step
# 0.5 x YADE's P-wave estimate. Then STEPS steps are timed.
#
#   yade -n -x -j1 docs/peers/yade_bonded_step.py   # 1 thread
#   yade -n -x -j2 docs/peers/yade_bonded_step.py   # 2 threads
#
# Environment: CSV (default target/bench-data/box_36500.csv), STEPS (default 200).
import os
import time

csv = os.environ.get("CSV", "target/bench-data/box_36500.csv")
steps = int(os.environ.get("STEPS", "200"))

spheres = []
with open(csv) as f:
    for line in f:
        line = line.strip()
        if not line or line.startswith("#") or line[0].isalpha():
            continue
        x, y, z, r = (float(v) for v in line.split(","))
        spheres.append((x, y, z, r))
mean_r = sum(s[3] for s in spheres) / len(spheres)

mat = O.materials.append(
    CohFrictMat(
        young=58e9,
        poisson=1.0,
        frictionAngle=atan(0.6),
        density=2650,
        isCohesive=True,
        normalCohesion=1e12,
        shearCohesion=1e12,
        momentRotationLaw=True,
        alphaKr=1.0,
        alphaKtw=1.0,
    )
)
for x, y, z, r in spheres:
    O.bodies.append(sphere((x, y, z), r, material=mat))

# Bond rule: gap < 0.02 mean radius, i.e. distance < (r1 + r2) * factor with
# factor = 1 + 0.02 mean_r / (2 mean_r) = 1.01 for the mean pair.
factor = 1.0 + 0.02 * mean_r / (2.0 * mean_r)
ig2 = Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=factor)
bo1 = Bo1_Sphere_Aabb(aabbEnlargeFactor=factor)
ip2 = Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True, setCohesionOnNewContacts=False)
O.engines = [
    ForceResetter(),
    InsertionSortCollider([bo1]),
    InteractionLoop([ig2], [ip2], [Law2_ScGeom6D_CohFrictPhys_CohesionMoment(useIncrementalForm=True, always_use_moment_law=True)]),
    NewtonIntegrator(damping=0.7, gravity=(0, 0, 0)),
]
O.dt = 0.5 * PWaveTimeStep()
O.step()
# New contacts after the bonding step are frictional and detected at contact.
ig2.interactionDetectionFactor = 1.0
bo1.aabbEnlargeFactor = 1.0
bonds = sum(1 for i in O.interactions if i.isReal and i.phys.cohesionBroken is False)
real = sum(1 for i in O.interactions if i.isReal)
O.run(5, True)
t = time.time()
O.run(steps, True)
dt = time.time() - t
print(
    "yade threads=%d spheres=%d bonds=%d real_interactions=%d ms_per_step=%.3f updates_per_s=%.3e"
    % (O.numThreads, len(spheres), bonds, real, 1e3 * dt / steps, real * steps / dt)
)
