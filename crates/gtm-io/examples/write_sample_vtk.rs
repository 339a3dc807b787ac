//! Write a small sample of every VTK file gtm-io produces, for checking by hand in ParaView or
//! with VTK's own readers:
//!
//! ```text
//! cargo run -p gtm-io --example write_sample_vtk -- /tmp/gtm-vtk-sample
//! ```
//!
//! Writes `ascii.vtu`, `binary.vtu` (a 5 x 4 x 3 lattice of spheres with `radius`, `velocity`
//! and `grain_id`), `discs.vtu` (two crack discs) `series.pvd` (three frames) and
//! `empty_ascii.vtu`/`empty_binary.vtu` (no points).

use gtm_core::{Real, Vec3};
use gtm_io::{write_discs_vtu, write_points_vtu_with, PointData, PvdIndex, VtuEncoding};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "gtm-vtk-sample".into()),
    );
    let mut pos = Vec::new();
    let mut radius: Vec<Real> = Vec::new();
    let mut vel = Vec::new();
    let mut grain = Vec::new();
    for i in 0..5 {
        for j in 0..4 {
            for k in 0..3 {
                let p = Vec3::new(i as Real, j as Real, k as Real) * 1e-3;
                pos.push(p);
                radius.push(4e-4 + 1e-5 * (i + j + k) as Real);
                vel.push(Vec3::new(0.0, 0.0, -p.z * 10.0));
                grain.push((i * 100 + j * 10 + k) as i64);
            }
        }
    }
    let data = [
        PointData::Scalar("radius", &radius),
        PointData::Vector("velocity", &vel),
        PointData::Int("grain_id", &grain),
    ];
    write_points_vtu_with(&dir.join("ascii.vtu"), &pos, &data, VtuEncoding::Ascii)?;
    write_points_vtu_with(&dir.join("binary.vtu"), &pos, &data, VtuEncoding::Base64)?;
    write_discs_vtu(
        &dir.join("discs.vtu"),
        &[Vec3::ZERO, Vec3::new(1e-3, 0.0, 0.0)],
        &[Vec3::Z, Vec3::X],
        &[2e-4, 3e-4],
        &[PointData::Scalar("break_time_s", &[1e-6, 2e-6])],
    )?;
    // Edge case: no points at all, in both encodings.
    write_points_vtu_with(
        &dir.join("empty_ascii.vtu"),
        &[],
        &[PointData::Scalar("radius", &[])],
        VtuEncoding::Ascii,
    )?;
    write_points_vtu_with(
        &dir.join("empty_binary.vtu"),
        &[],
        &[PointData::Scalar("radius", &[])],
        VtuEncoding::Base64,
    )?;
    let mut pvd = PvdIndex::new();
    for (t, f) in [
        (0.0, "ascii.vtu"),
        (1e-6, "binary.vtu"),
        (2e-6, "binary.vtu"),
    ] {
        pvd.push_and_write(t, f, &dir.join("series.pvd"))?;
    }
    println!("wrote {}", dir.display());
    Ok(())
}
