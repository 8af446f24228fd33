//! Dynamic wrinkles on the bent and twisted cylinder: nothing at rest; at every bend
//! the wrinkled curve, measured on the output mesh, keeps its rest length; the folds
//! grow with the compression; what lies outside the region never moves; the curve
//! placed automatically runs over the inside of the bend.

use osteon::builtin::cylinder;
use osteon::deform::wrinkles::{across_joint, bend_direction};
use osteon::deform::{DeformError, Wrinkle, Wrinkles};
use osteon::glam::{Mat4, Quat, Vec3};
use osteon::skin::{lbs, NormalMode};

const RINGS: usize = 81;
const SEGMENTS: usize = 64;

/// The cylinder skinned by LBS with the middle joint at `q`: positions and normals.
fn skinned(c: &osteon::builtin::SkinnedCylinder, q: Quat) -> (Vec<Vec3>, Vec<Vec3>) {
    let n = c.mesh.num_vertices();
    let (mut p, mut nr) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n]);
    lbs(
        &c.palette(q),
        &c.weights,
        &c.mesh.positions,
        &c.mesh.normals,
        &mut p,
        &mut nr,
        NormalMode::Cofactor,
    )
    .unwrap();
    (p, nr)
}

/// The vertices along the cylinder's -X side (where a bend about +Z folds it) from
/// y = 0.6 to 1.4.
fn inside_path() -> Vec<u32> {
    // Ring r holds y = 2 r / (RINGS - 1); segment s the angle 2 pi s / SEGMENTS, so
    // SEGMENTS / 2 faces -X.
    (24..=56)
        .map(|r| (r * SEGMENTS + SEGMENTS / 2) as u32)
        .collect()
}

/// One wrinkle of `waves` folds along `path` (radius 0.15) on the cylinder, and the
/// path's rest length.
fn inside_wrinkle(
    c: &osteon::builtin::SkinnedCylinder,
    path: &[u32],
    waves: usize,
) -> (Wrinkles, f64) {
    let w = Wrinkles::new(
        &c.mesh.positions,
        &[Wrinkle {
            path: path.to_vec(),
            waves,
            radius: 0.15,
        }],
    )
    .unwrap();
    (w, length(&c.mesh.positions, path))
}

fn length(p: &[Vec3], path: &[u32]) -> f64 {
    path.windows(2)
        .map(|w| (p[w[1] as usize] - p[w[0] as usize]).as_dvec3().length())
        .sum()
}

#[test]
fn folds_rise_so_that_the_curve_keeps_its_rest_length_at_every_bend() {
    let c = cylinder(RINGS, SEGMENTS);
    let path = inside_path();
    for p in &path {
        assert!(c.mesh.positions[*p as usize].x < -0.24);
    }
    let (w, rest) = inside_wrinkle(&c, &path, 3);
    // At rest: nothing moves.
    let (mut p, n) = skinned(&c, Quat::IDENTITY);
    let before = p.clone();
    assert_eq!(w.apply(&mut p, &n).unwrap(), vec![0.0]);
    assert_eq!(p, before);
    for deg in (10..=120).step_by(10) {
        let q = Quat::from_rotation_z((deg as f32).to_radians());
        let (mut p, n) = skinned(&c, q);
        let compressed = length(&p, &path);
        assert!(
            compressed < rest * 0.995,
            "{deg}: LBS compresses the inside"
        );
        let skinned_p = p.clone();
        let h = w.apply(&mut p, &n).unwrap()[0];
        let wrinkled = length(&p, &path);
        assert!(
            (wrinkled - rest).abs() <= 0.01 * rest,
            "{deg} degrees: {wrinkled} against the rest length {rest}"
        );
        assert!(h > 0.0, "{deg} degrees");
        // Outside the region (the far side, the ends) nothing moves; inside, only
        // along the normal (beyond the rounding of a tiny step).
        for (v, (a, b)) in skinned_p.iter().zip(&p).enumerate() {
            let r = c.mesh.positions[v];
            let d = *b - *a;
            if r.x > 0.0 || (r.y - 1.0).abs() > 0.45 {
                assert_eq!(d, Vec3::ZERO, "vertex {v} at {r}");
            } else if d.length() > 1e-4 {
                assert!(
                    d.normalize().dot(n[v].normalize()) > 0.9999,
                    "vertex {v}: {d} along {}",
                    n[v]
                );
            }
        }
    }
}

#[test]
fn the_folds_grow_with_the_compression() {
    // The cylinder squeezed along its axis, normals as at rest: the more it is
    // squeezed, the higher the folds (at a bend the normals turn as well, so there the
    // amplitude also answers to their turning).
    let c = cylinder(RINGS, SEGMENTS);
    let path = inside_path();
    let (w, rest) = inside_wrinkle(&c, &path, 3);
    let mut last = 0.0;
    for k in 1..=9 {
        let squeeze = 1.0 - 0.05 * k as f32;
        let mut p: Vec<Vec3> = c
            .mesh
            .positions
            .iter()
            .map(|q| Vec3::new(q.x, 1.0 + (q.y - 1.0) * squeeze, q.z))
            .collect();
        let h = w.apply(&mut p, &c.mesh.normals).unwrap()[0];
        assert!(h > last, "squeezed to {squeeze}: {h} after {last}");
        assert!((length(&p, &path) - rest).abs() <= 0.01 * rest);
        // The continuous fold h/2 (1 - cos 2 pi m s) over the straight length l has
        // length l ∫ sqrt(1 + (pi h m / l)^2 sin^2(2 pi m s)) ds: its h for the rest
        // length, by quadrature and bisection here, against the curve's 33 points.
        let l = rest * squeeze as f64;
        let arc = |h: f64| {
            let k = std::f64::consts::PI * h * 3.0 / l;
            let steps = 4000;
            (0..steps)
                .map(|i| {
                    let x = (i as f64 + 0.5) / steps as f64;
                    (1.0 + (k * (std::f64::consts::TAU * 3.0 * x).sin()).powi(2)).sqrt()
                })
                .sum::<f64>()
                * l
                / steps as f64
        };
        let (mut lo, mut hi) = (0.0, rest);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if arc(mid) < rest {
                lo = mid
            } else {
                hi = mid
            }
        }
        let smooth = 0.5 * (lo + hi);
        assert!(
            ((h as f64) - smooth).abs() < 0.05 * smooth,
            "squeezed to {squeeze}: {h} against the smooth fold's {smooth}"
        );
        last = h;
    }
}

#[test]
fn a_twist_that_does_not_compress_raises_nothing_and_lengths_hold() {
    let c = cylinder(RINGS, SEGMENTS);
    let path = inside_path();
    let (w, rest) = inside_wrinkle(&c, &path, 2);
    for deg in (0..=180).step_by(30) {
        let (mut p, n) = skinned(&c, Quat::from_rotation_y((deg as f32).to_radians()));
        let skinned_len = length(&p, &path);
        let h = w.apply(&mut p, &n).unwrap()[0];
        let l = length(&p, &path);
        if skinned_len >= rest {
            assert_eq!(h, 0.0, "{deg}");
        } else {
            // LBS pulls the twisted middle inward: a compression the folds take up.
            assert!((l - rest).abs() <= 0.01 * rest, "{deg}: {l} vs {rest}");
        }
    }
}

#[test]
fn the_curve_placed_across_the_joint_runs_over_the_inside_of_the_bend() {
    let c = cylinder(RINGS, SEGMENTS);
    let joints = osteon::rig::rest_positions(&c.skeleton);
    let bend = &c.clips().into_iter().find(|(n, _)| n == "bend").unwrap().1;
    let inside = bend_direction(&c.skeleton, Mat4::IDENTITY, bend, 1).unwrap();
    // Bending about +Z swings the child bone toward -X.
    assert!(inside.normalize().dot(-Vec3::X) > 0.99, "{inside}");
    let twist = &c.clips().into_iter().find(|(n, _)| n == "twist").unwrap().1;
    assert_eq!(bend_direction(&c.skeleton, Mat4::IDENTITY, twist, 1), None);
    let wr = across_joint(&c.mesh, &c.skeleton, &joints, 1, inside, 3).unwrap();
    let ps: Vec<Vec3> = wr
        .path
        .iter()
        .map(|&v| c.mesh.positions[v as usize])
        .collect();
    assert!(ps.iter().all(|p| p.x < -0.2), "{ps:?}");
    let (lo, hi) = ps
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p.y), b.max(p.y)));
    assert!(
        lo < 0.85 && hi > 1.15,
        "the path crosses the joint: {lo} to {hi}"
    );
    assert_eq!(wr.waves, 3);
    // And it wrinkles the bent cylinder as the hand-made one does.
    let w = Wrinkles::new(&c.mesh.positions, std::slice::from_ref(&wr)).unwrap();
    let (mut p, n) = skinned(&c, Quat::from_rotation_z(1.2));
    let h = w.apply(&mut p, &n).unwrap()[0];
    assert!(h > 0.0);
    let rest = length(&c.mesh.positions, &wr.path);
    assert!((length(&p, &wr.path) - rest).abs() <= 0.01 * rest);
    // No child bone: said so.
    let e = across_joint(&c.mesh, &c.skeleton, &joints, 2, inside, 3).unwrap_err();
    assert!(e.to_string().contains("bone1_end"), "{e}");
}

#[test]
fn bad_wrinkles_are_refused_with_what_is_wrong() {
    let c = cylinder(RINGS, SEGMENTS);
    let rest = &c.mesh.positions;
    let path = inside_path();
    let make = |path: Vec<u32>, waves, radius| {
        Wrinkles::new(
            rest,
            &[Wrinkle {
                path,
                waves,
                radius,
            }],
        )
    };
    let e = make(vec![0, 1, 2, 999_999], 1, 0.1)
        .unwrap_err()
        .to_string();
    assert!(e.contains("999999"), "{e}");
    let e = make(path.clone(), 9, 0.1).unwrap_err().to_string();
    assert!(e.contains("9 folds along 33 points"), "{e}");
    assert!(make(path.clone(), 0, 0.1).is_err());
    assert!(make(path.clone(), 2, f32::NAN).is_err());
    assert!(make(vec![5], 1, 0.1).is_err());
    assert!(make(vec![5, 5, 5, 5], 1, 0.1).is_err());
    let w = make(path, 2, 0.1).unwrap();
    let mut p = vec![Vec3::ZERO; 3];
    assert!(matches!(
        w.apply(&mut p, &[Vec3::Y; 3]),
        Err(DeformError::Length { .. })
    ));
}

#[test]
fn on_a_generated_body_the_elbow_curve_keeps_its_length_and_only_the_elbow_moves() {
    use osteon::builtin::ElbowBend;
    for (degrees, waves) in [(30.0, 3), (75.0, 3), (100.0, 2)] {
        let e = ElbowBend::new(degrees, waves).unwrap();
        let path = &e.wrinkle.path;
        let rest = length(&e.rest.positions, path);
        let plain = length(&e.plain.positions, path);
        let wrinkled = length(&e.wrinkled.positions, path);
        assert!(
            plain < 0.97 * rest,
            "{degrees}: LBS compresses the inside ({plain} of {rest})"
        );
        assert!(
            (wrinkled - rest).abs() <= 0.01 * rest,
            "{degrees} degrees: wrinkled curve {wrinkled}, rest {rest}"
        );
        // Nothing moves beyond the region: farther from the elbow than the curve
        // reaches plus its radius, the body is the plain skinned one.
        let reach = path
            .iter()
            .map(|&i| e.plain.positions[i as usize].distance(e.elbow))
            .fold(0.0f32, f32::max)
            + e.wrinkle.radius;
        let mut moved_far = 0;
        for (p, q) in e.plain.positions.iter().zip(&e.wrinkled.positions) {
            if p.distance(e.elbow) > 1.5 * reach && p != q {
                moved_far += 1;
            }
        }
        assert_eq!(moved_far, 0, "{degrees} degrees");
    }
}
