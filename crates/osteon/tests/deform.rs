//! Free-form deformation against a naive f64 triple sum and its closed-form
//! properties (rest lattice, affine invariance), and skinning + FFD on the bent
//! cylinder: rest pose unchanged, a rigid palette moves it rigidly, a region lattice
//! leaves what lies outside to plain skinning without a seam.

mod common;

use osteon::builtin::cylinder;
use osteon::deform::{ffd, DeformError, Lattice, SkinnedLattice};
use osteon::glam::{Mat3, Mat4, Quat, Vec3};
use osteon::skin::{lbs, NormalMode};

use common::Rng;

fn points(rng: &mut Rng, n: usize, lo: Vec3, hi: Vec3) -> Vec<Vec3> {
    (0..n)
        .map(|_| lo + (hi - lo) * Vec3::new(rng.next(), rng.next(), rng.next()))
        .collect()
}

fn binom(n: usize, k: usize) -> f64 {
    (1..=k).fold(1.0, |acc, i| acc * (n + 1 - i) as f64 / i as f64)
}

/// `Σ_ijk B_i(s) B_j(t) B_k(u) P_ijk` by the book, in f64.
fn naive(p: Vec3, l: &Lattice, control: &[Vec3]) -> [f64; 3] {
    let [a, b, c] = l.divisions;
    let s = (p - l.min) / (l.max - l.min);
    let b_ = |d: usize, i: usize, x: f32| {
        let x = x as f64;
        binom(d, i) * x.powi(i as i32) * (1.0 - x).powi((d - i) as i32)
    };
    let mut out = [0.0f64; 3];
    for i in 0..=a {
        for j in 0..=b {
            for k in 0..=c {
                let w = b_(a, i, s.x) * b_(b, j, s.y) * b_(c, k, s.z);
                let q = control[(i * (b + 1) + j) * (c + 1) + k];
                for (o, v) in out.iter_mut().zip([q.x, q.y, q.z]) {
                    *o += w * v as f64;
                }
            }
        }
    }
    out
}

#[test]
fn the_rest_lattice_gives_every_point_back_and_affine_maps_carry_over() {
    let mut rng = Rng(18581050328);
    let (lo, hi) = (Vec3::new(-1.0, 0.5, -2.0), Vec3::new(2.0, 3.0, 1.5));
    let pts = points(&mut rng, 500, lo, hi);
    for divisions in [[1, 1, 1], [2, 3, 4], [5, 1, 2], [4, 4, 4]] {
        let l = Lattice::new(lo, hi, divisions).unwrap();
        let e = l.embed(&pts);
        let mut out = vec![Vec3::ZERO; pts.len()];
        e.deform(&l.rest_control(), &mut out).unwrap();
        for (p, q) in pts.iter().zip(&out) {
            assert!((*p - *q).length() < 2e-6 * 4.0, "{divisions:?}: {p} -> {q}");
        }
        // An affine map of the control points moves every point by it.
        let m = Mat3::from_cols(
            Vec3::new(1.2, 0.1, -0.3),
            Vec3::new(0.2, 0.8, 0.1),
            Vec3::new(0.0, -0.4, 1.1),
        );
        let t = Vec3::new(0.5, -1.0, 2.0);
        let moved: Vec<Vec3> = l.rest_control().iter().map(|&c| m * c + t).collect();
        e.deform(&moved, &mut out).unwrap();
        for (p, q) in pts.iter().zip(&out) {
            assert!((m * *p + t - *q).length() < 2e-5, "{divisions:?}");
        }
    }
}

#[test]
fn any_lattice_against_the_bernstein_sum_in_f64() {
    let mut rng = Rng(29198793372);
    let (lo, hi) = (Vec3::splat(-1.0), Vec3::new(1.0, 2.0, 0.5));
    let l = Lattice::new(lo, hi, [2, 3, 4]).unwrap();
    let control: Vec<Vec3> = l
        .rest_control()
        .iter()
        .map(|&c| c + Vec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5) * 0.6)
        .collect();
    let pts = points(&mut rng, 400, lo, hi);
    let shape = [3, 4, 5];
    let out = ffd(&pts, lo, hi, shape, &control).unwrap();
    for (p, q) in pts.iter().zip(&out) {
        let want = naive(*p, &l, &control);
        for (a, b) in [q.x, q.y, q.z].iter().zip(want) {
            assert!((*a as f64 - b).abs() < 1e-5, "{a} vs {b}");
        }
    }
    // The corners of the box go to the corner control points.
    let corner = ffd(&[hi], lo, hi, shape, &control).unwrap()[0];
    assert!((corner - *control.last().unwrap()).length() < 1e-5);
    // Points outside the box are clamped onto it, and said to be outside.
    let e = l.embed(&[hi + Vec3::ONE, lo]);
    assert_eq!(e.inside(), &[false, true]);
}

#[test]
fn refusals() {
    let (lo, hi) = (Vec3::ZERO, Vec3::ONE);
    assert!(matches!(
        Lattice::new(hi, lo, [1, 1, 1]),
        Err(DeformError::Box { .. })
    ));
    assert!(matches!(
        Lattice::new(lo, Vec3::new(1.0, 0.0, 1.0), [1, 1, 1]),
        Err(DeformError::Box { .. })
    ));
    assert!(matches!(
        Lattice::new(lo, Vec3::new(f32::NAN, 1.0, 1.0), [1, 1, 1]),
        Err(DeformError::Box { .. })
    ));
    assert!(matches!(
        Lattice::new(lo, hi, [0, 1, 1]),
        Err(DeformError::Divisions(_))
    ));
    assert!(matches!(
        Lattice::new(lo, hi, [1, 33, 1]),
        Err(DeformError::Divisions(_))
    ));
    assert!(matches!(
        Lattice::around(&[], [1, 1, 1], 0.1),
        Err(DeformError::NoPoints)
    ));
    let l = Lattice::new(lo, hi, [2, 2, 2]).unwrap();
    let e = l.embed(&[Vec3::splat(0.5)]);
    let mut out = [Vec3::ZERO];
    assert!(matches!(
        e.deform(&l.rest_control()[1..], &mut out),
        Err(DeformError::Length { .. })
    ));
    assert!(matches!(
        e.deform(&l.rest_control(), &mut []),
        Err(DeformError::Length { .. })
    ));
    assert!(ffd(&[Vec3::ZERO], lo, hi, [0, 2, 2], &[]).is_err());
    // A single point: a box grown around it.
    let one = Lattice::around(&[Vec3::ONE], [1, 1, 1], 0.0).unwrap();
    assert!(one.contains(Vec3::ONE));
}

#[test]
fn a_skinned_lattice_on_the_bent_cylinder() {
    let c = cylinder(41, 32);
    let joints = osteon::rig::rest_positions(&c.skeleton);
    let pts = &c.mesh.positions;
    let whole = Lattice::around(pts, [2, 6, 2], 0.05).unwrap();
    let sl = SkinnedLattice::by_distance(whole, &c.skeleton, &joints, 2, pts, false).unwrap();
    let mut control = vec![Vec3::ZERO; whole.num_control()];
    let mut out = vec![Vec3::ZERO; pts.len()];
    // At rest nothing moves.
    let rest = c.palette(Quat::IDENTITY);
    sl.deform(&rest, &[], &mut control, &mut out).unwrap();
    for (p, q) in pts.iter().zip(&out) {
        assert!((*p - *q).length() < 1e-5);
    }
    // A palette that moves every joint by one rigid transform moves the mesh by it.
    let rigid =
        Mat4::from_rotation_translation(Quat::from_rotation_x(0.7), Vec3::new(1.0, 2.0, 3.0));
    let moved: Vec<Mat4> = rest.iter().map(|m| rigid * *m).collect();
    sl.deform(&moved, &[], &mut control, &mut out).unwrap();
    for (p, q) in pts.iter().zip(&out) {
        assert!((rigid.transform_point3(*p) - *q).length() < 1e-4);
    }
    // Bent 90 degrees: the mesh follows the bend (the top cap turns with the second
    // bone) and keeps its volume about as LBS does (a smooth blend of skinned points).
    let bend = c.palette(Quat::from_rotation_z(std::f32::consts::FRAC_PI_2));
    sl.deform(&bend, &[], &mut control, &mut out).unwrap();
    let mut skinned = vec![Vec3::ZERO; pts.len()];
    lbs(
        &bend,
        &c.weights,
        pts,
        &[],
        &mut skinned,
        &mut [],
        NormalMode::Rigid,
    )
    .unwrap();
    let top = pts
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.y.total_cmp(&b.1.y))
        .unwrap()
        .0;
    assert!(
        (out[top] - skinned[top]).length() < 0.05 * c.length,
        "{} vs {}",
        out[top],
        skinned[top]
    );
    let (v0, vl, vf) = (
        c.mesh.volume(),
        c.mesh.volume_of(&skinned),
        c.mesh.volume_of(&out),
    );
    let strain = |q: &[Vec3]| {
        c.mesh
            .triangles()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .map(|(a, b)| {
                let (a, b) = (a as usize, b as usize);
                ((q[a] - q[b]).length() / (pts[a] - pts[b]).length() - 1.0).abs()
            })
            .fold(0.0f32, f32::max)
    };
    // Smoother than LBS: its largest edge stretch about half LBS's (0.50 against 0.90
    // here), for more volume lost in the bend (0.73 of the rest against LBS's 0.96;
    // finer lattices keep more: 4x12x4 0.79).
    let (sf, sl_) = (strain(&out), strain(&skinned));
    assert!(sf < 0.7 * sl_, "edge strain {sf} (FFD) against {sl_} (LBS)");
    assert!(
        vf / v0 > 0.65 && vf / v0 < 1.0,
        "volume {vl} (LBS) {vf} (FFD) of {v0}"
    );

    // A region lattice around the middle joint: outside it, plain skinning exactly;
    // across its faces no seam.
    let mid = Lattice::new(
        Vec3::new(-0.4, 0.6, -0.4),
        Vec3::new(0.4, 1.4, 0.4),
        [2, 2, 2],
    )
    .unwrap();
    let region = SkinnedLattice::by_distance(mid, &c.skeleton, &joints, 2, pts, true).unwrap();
    assert!(region.is_region());
    let mut control = vec![Vec3::ZERO; mid.num_control()];
    region
        .deform(&bend, &skinned, &mut control, &mut out)
        .unwrap();
    for (i, p) in pts.iter().enumerate() {
        let s = mid.local(*p);
        let r = s.min(Vec3::ONE - s).min_element();
        if r <= 0.0 {
            assert_eq!(out[i], skinned[i], "outside the region");
        } else if r < 0.01 {
            assert!(
                (out[i] - skinned[i]).length() < 0.02 * c.length,
                "seam at {p}"
            );
        }
    }
    // Without the skinned points a region lattice says what it needs.
    assert!(region.deform(&bend, &[], &mut control, &mut out).is_err());
}

#[test]
fn morph_targets_of_a_real_file_against_the_dense_sum() {
    use osteon::deform::{morph_mesh, MorphTargets, SparseTarget};
    let Some(dir) = common::shared_data() else {
        return;
    };
    let g = osteon::io::gltf::read_gltf(dir.join("mesh/SimpleMorph.gltf")).unwrap();
    let m = &g.meshes[0];
    assert_eq!(m.morph_targets.len(), 2);
    let n = m.mesh.num_vertices();
    let t = MorphTargets::from_dense(n, &m.morph_targets).unwrap();
    // Sparse: only the vertices a target moves.
    for (s, d) in t.targets().iter().zip(&m.morph_targets) {
        let moved = d.positions.iter().filter(|p| **p != Vec3::ZERO).count();
        assert!(s.vertices.len() >= moved && s.vertices.len() <= n);
    }
    for w in [[0.0, 0.0], [1.0, 0.0], [0.25, 0.75], [-0.5, 2.0]] {
        let out = morph_mesh(&m.mesh, &t, &w).unwrap();
        for v in 0..n {
            let mut want = m.mesh.positions[v].as_dvec3();
            for (k, d) in m.morph_targets.iter().enumerate() {
                want += d.positions[v].as_dvec3() * w[k] as f64;
            }
            assert!(
                (out.positions[v].as_dvec3() - want).length() < 1e-6,
                "{w:?} {v}"
            );
            assert!((out.normals[v].length() - 1.0).abs() < 1e-5);
        }
        if w == [0.0, 0.0] {
            assert_eq!(out.positions, m.mesh.positions);
        }
    }
    // Refusals: weights of another count, a vertex past the mesh, deltas missing.
    let mut o = vec![Vec3::ZERO; n];
    assert!(t
        .morph(&[1.0], &m.mesh.positions, &[], &mut o, &mut [])
        .is_err());
    let bad = SparseTarget {
        vertices: vec![n as u32],
        positions: vec![Vec3::X],
        normals: vec![],
        tangents: vec![],
    };
    assert!(MorphTargets::new(n, vec![bad]).is_err());
    let short = SparseTarget {
        vertices: vec![0, 1],
        positions: vec![Vec3::X],
        normals: vec![],
        tangents: vec![],
    };
    assert!(MorphTargets::new(n, vec![short]).is_err());
    // The weights track of its animation: at each key, the key's weights.
    let tr = &g.morph_animations[0].tracks[0];
    for (k, &time) in tr.times.iter().enumerate() {
        let w = osteon::deform::morph::weights_at(&g, 0, Some(&g.morph_animations[0].name), time);
        let key = &tr.values[k * tr.targets..(k + 1) * tr.targets];
        assert_eq!(w, key.to_vec(), "key {k}");
    }
    assert_eq!(osteon::deform::morph::weights_at(&g, 0, None, 0.0).len(), 2);
}

#[test]
fn a_scene_at_rest_puts_each_mesh_where_its_node_is() {
    // RobotExpressive: two skinned hands and twelve rigid pieces under joints (the
    // head has the morph targets). At the rest pose, a rigid piece placed through its
    // joint's forward kinematics lands where the file's node hierarchy puts it.
    use osteon::deform::scene::scene_mesh;
    let Some(dir) = common::shared_data() else {
        return;
    };
    let g = osteon::io::gltf::read_gltf(dir.join("mesh/RobotExpressive.glb")).unwrap();
    let rest = scene_mesh(&g, None, 0.0, osteon::skin::Method::Lbs).unwrap();
    let mut first = 0;
    let mut rigid = 0;
    for m in &g.meshes {
        let n = m.mesh.num_vertices();
        let here = &rest.positions[first..first + n];
        if m.parent_joint.is_some() && m.skin.is_none() {
            rigid += 1;
            let morphs = osteon::deform::MorphTargets::from_dense(n, &m.morph_targets).unwrap();
            let base = if m.morph_targets.is_empty() {
                m.mesh.positions.clone()
            } else {
                osteon::deform::morph_mesh(&m.mesh, &morphs, &m.morph_weights)
                    .unwrap()
                    .positions
            };
            for (p, q) in base.iter().zip(here) {
                let want = m.transform.transform_point3(*p);
                assert!(
                    (want - *q).length() < 1e-4 * (1.0 + want.length()),
                    "{}: {want} vs {q}",
                    m.name
                );
            }
        }
        first += n;
    }
    assert_eq!(first, rest.num_vertices());
    assert!(rigid >= 10, "{rigid} rigid meshes");
    // A morph-only mesh at a time of its animation: base + weights . deltas, at its node.
    let s = osteon::io::gltf::read_gltf(dir.join("mesh/SimpleMorph.gltf")).unwrap();
    let name = s.morph_animations[0].name.clone();
    let m = &s.meshes[0];
    let at = scene_mesh(&s, Some(&name), 0.5, osteon::skin::Method::Lbs).unwrap();
    let w = osteon::deform::morph::weights_at(&s, 0, Some(&name), 0.5);
    for v in 0..m.mesh.num_vertices() {
        let mut p = m.mesh.positions[v];
        for (k, t) in m.morph_targets.iter().enumerate() {
            p += t.positions[v] * w[k];
        }
        assert!((m.transform.transform_point3(p) - at.positions[v]).length() < 1e-5);
    }
}

#[test]
fn tangent_deltas_read_morphed_and_written_back() {
    // SimpleMorph given tangents and tangent deltas, written and read back (the
    // Khronos validator checks the file), then morphed: xyz = normalize(t0 + w dt),
    // the handedness kept.
    let Some(dir) = common::shared_data() else {
        return;
    };
    let mut g = osteon::io::gltf::read_gltf(dir.join("mesh/SimpleMorph.gltf")).unwrap();
    let n = g.meshes[0].mesh.num_vertices();
    let mut rng = Rng(99);
    g.meshes[0].mesh.tangents = (0..n)
        .map(|_| rng.vec(1.0).normalize().extend(-1.0))
        .collect();
    for t in &mut g.meshes[0].morph_targets {
        t.tangents = (0..n).map(|_| rng.vec(0.3)).collect();
    }
    let want: Vec<Vec<Vec3>> = g.meshes[0]
        .morph_targets
        .iter()
        .map(|t| t.tangents.clone())
        .collect();
    let out = common::scratch("tangent-deltas").join("m.gltf");
    osteon::io::gltf::write_gltf_document(&out, &g).unwrap();
    common::check_with_other_tools(std::slice::from_ref(&out));
    let back = osteon::io::gltf::read_gltf(&out).unwrap();
    let m = &back.meshes[0];
    for (t, w) in m.morph_targets.iter().zip(&want) {
        for (a, b) in t.tangents.iter().zip(w) {
            assert!((*a - *b).length() < 1e-6);
        }
    }
    let targets = osteon::deform::MorphTargets::from_dense(n, &m.morph_targets).unwrap();
    let w = [0.4f32, 0.8];
    let morphed = osteon::deform::morph_mesh(&m.mesh, &targets, &w).unwrap();
    for v in 0..n {
        let t0 = m.mesh.tangents[v];
        let mut x = t0.truncate().as_dvec3();
        for (k, t) in m.morph_targets.iter().enumerate() {
            x += t.tangents[v].as_dvec3() * w[k] as f64;
        }
        let got = morphed.tangents[v];
        assert!(
            (got.truncate().as_dvec3() - x.normalize()).length() < 1e-5,
            "{v}"
        );
        assert_eq!(got.w, t0.w);
    }
}
