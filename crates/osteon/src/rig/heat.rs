//! Skin weights by bone heat (Baran and Popović, "Automatic rigging and animation of
//! 3D characters", SIGGRAPH 2007): each joint's weights are the equilibrium of heat
//! diffusing over the surface from the bones, `(-L + H) w_i = H p_i`.
//!
//! `L` is the cotangent Laplacian, assembled in its symmetric form
//! `(-L_cot + M H) w_i = M H p_i` with `M` the lumped vertex areas, so that one sparse
//! Cholesky factorisation (faer) serves every joint; `H_jj = c / d_j²` with `d_j` the
//! distance from vertex j to the nearest bone it can see (a segment to the bone that
//! crosses no triangle, tested on an [`AabbTree`]), and `p_ij = 1` (1/k for k ties) when
//! that bone is joint i's. Vertices at the same place are welded first, so that seams
//! of texture coordinates do not cut the surface; pieces of the mesh that see no bone
//! get weights by distance instead, and are reported. Every tolerance is relative to
//! the mesh's size, so the same mesh in centimetres or metres gives the same weights.

use super::aabb_tree::AabbTree;
use super::distance::{bones_at, distance_weights_at, rest_positions};
use super::laplacian::{cotangent, subdivide, SurfaceEdges};
use crate::mesh::Mesh;
use crate::skeleton::Skeleton;
use crate::skin::{SkinWeights, WeightsError};
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};
use glam::{DVec3, Vec3};
use std::collections::HashMap;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeatOptions {
    /// Influences kept per vertex.
    pub influences: usize,
    /// Weights below this are dropped (then the rest renormalised).
    pub prune: f32,
    /// The heat constant `c` of `H_jj = c / d_j²`: larger keeps each vertex closer to
    /// its nearest bone. 2 (the paper's value is 1) fits the artists' weights of the
    /// test characters best, on a refined surface (see `solve_vertices`).
    pub c: f64,
    /// A coarser surface is solved on a refinement of itself (midpoint subdivision, the
    /// shape unchanged) with at least this many vertices: the cotangent Laplacian of a
    /// few hundred triangles diffuses heat too coarsely. Weights are then read at the
    /// original vertices.
    pub solve_vertices: usize,
}

impl Default for HeatOptions {
    fn default() -> Self {
        HeatOptions {
            influences: 4,
            prune: 0.01,
            c: 2.0,
            solve_vertices: 8000,
        }
    }
}

/// What the heat solve found and repaired.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HeatReport {
    /// Vertices merged with another at the same place.
    pub welded_vertices: usize,
    /// Triangles of zero area, left out of the Laplacian.
    pub degenerate_triangles: usize,
    /// Connected pieces of the (welded) surface.
    pub pieces: usize,
    /// Vertex counts of the pieces that see no bone: weighted by distance.
    pub blind_pieces: Vec<usize>,
    /// Vertices that see no bone (they take their heat from their neighbours).
    pub blind_vertices: usize,
    /// Times the surface was subdivided for the solve (see
    /// [`HeatOptions::solve_vertices`]).
    pub subdivisions: usize,
    /// Seconds spent on each phase.
    pub timings: HeatTimings,
}

/// Where the time of a heat solve goes, in seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HeatTimings {
    /// Welding, cotangent weights, areas, pieces.
    pub laplacian: f64,
    /// The AABB tree and the segment casts to the bones.
    pub visibility: f64,
    /// Assembling and factorising the sparse system.
    pub factorisation: f64,
    /// One solve per joint, then pruning and top-K.
    pub solves: f64,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HeatError {
    #[error("the skeleton has no joint")]
    NoJoints,
    #[error("the heat system could not be factorised: {0}")]
    Solver(String),
    #[error(transparent)]
    Weights(#[from] WeightsError),
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        parent[i as usize] = parent[parent[i as usize] as usize];
        i = parent[i as usize];
    }
    i
}

/// Heat weights for `mesh` bound to `skeleton` in its rest pose.
pub fn heat_weights(
    mesh: &Mesh,
    skeleton: &Skeleton,
    options: &HeatOptions,
) -> Result<(SkinWeights, HeatReport), HeatError> {
    if skeleton.is_empty() {
        return Err(HeatError::NoJoints);
    }
    heat_weights_at(mesh, skeleton, &rest_positions(skeleton), options)
}

/// [`heat_weights`] with the joints at `joint_positions` (model space: the bind pose).
pub fn heat_weights_at(
    mesh: &Mesh,
    skeleton: &Skeleton,
    joint_positions: &[Vec3],
    options: &HeatOptions,
) -> Result<(SkinWeights, HeatReport), HeatError> {
    heat_weights_with_progress(mesh, skeleton, joint_positions, options, &mut |_, _| {})
}

/// The phases of a heat solve, for progress reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeatPhase {
    Laplacian,
    Visibility,
    Factorisation,
    Solves,
}

/// Surfaces from this many vertices on look for their visible bones on all cores
/// (feature `parallel`).
const PARALLEL_VERTICES: usize = 4096;

/// [`heat_weights_at`] calling `progress(phase, fraction done)` along the way (often in
/// the visibility phase, which is the longest; at the start of the others), so that a
/// front end can draw a progress bar. The core itself prints nothing.
pub fn heat_weights_with_progress(
    mesh: &Mesh,
    skeleton: &Skeleton,
    joint_positions: &[Vec3],
    options: &HeatOptions,
    progress: &mut dyn FnMut(HeatPhase, f32),
) -> Result<(SkinWeights, HeatReport), HeatError> {
    progress(HeatPhase::Laplacian, 0.0);
    if skeleton.is_empty() || joint_positions.len() != skeleton.len() {
        return Err(HeatError::NoJoints);
    }
    let mut report = HeatReport::default();
    let mut clock = std::time::Instant::now();
    let mut lap = |slot: &mut f64| {
        *slot = clock.elapsed().as_secs_f64();
        clock = std::time::Instant::now();
    };
    let size = mesh.diagonal().max(f32::MIN_POSITIVE) as f64;
    // Weld vertices closer than a millionth of the size (quantised positions).
    let (rep, welded) = mesh.weld(1e-6);
    let mut pos: Vec<DVec3> = Vec::with_capacity(welded);
    for (p, &id) in mesh.positions.iter().zip(&rep) {
        if id as usize == pos.len() {
            pos.push(p.as_dvec3());
        }
    }
    report.welded_vertices = mesh.num_vertices() - pos.len();
    let mut tris: Vec<[u32; 3]> = mesh
        .triangles()
        .map(|t| t.map(|i| rep[i as usize]))
        .collect();
    // The welded vertices stay first: the weights are read at them in the end.
    let original = pos.len();
    while pos.len() < options.solve_vertices && !tris.is_empty() && report.subdivisions < 4 {
        tris = subdivide(&mut pos, &tris);
        report.subdivisions += 1;
    }
    let n = pos.len();

    // Cotangent weights and lumped areas; pieces joined by the triangles used.
    let edges = SurfaceEdges::new(&tris);
    let cot = cotangent(&pos, &tris, &edges, size, f64::INFINITY);
    report.degenerate_triangles = cot.degenerate;
    let area = cot.areas;
    let mut parent: Vec<u32> = (0..n as u32).collect();
    for (&[a, b, c], _) in tris.iter().zip(&cot.used).filter(|x| *x.1) {
        for (i, j) in [(a, b), (b, c)] {
            let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
            parent[ri as usize] = rj;
        }
    }
    let piece: Vec<u32> = (0..n as u32).map(|i| find(&mut parent, i)).collect();

    lap(&mut report.timings.laplacian);
    // Nearest visible bone of each vertex.
    let bones = bones_at(skeleton, joint_positions);
    let welded = Mesh {
        positions: pos.iter().map(|p| p.as_vec3()).collect(),
        indices: tris.iter().flatten().copied().collect(),
        ..Mesh::default()
    };
    let tree = AabbTree::new(&welded);
    let mut heat = vec![0.0f64; n];
    let mut target: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    let mut sees: HashMap<u32, bool> = HashMap::new();
    // The heat and the bones of a vertex: `c / d²` for the nearest visible bone, and
    // that bone with any other visible one as near (1/k each); `None` if none is.
    let visible_bones = |j: usize| -> Option<(f64, Vec<(usize, f64)>)> {
        let p = pos[j].as_vec3();
        let mut cand: Vec<(f32, usize, Vec3)> = bones
            .iter()
            .map(|b| {
                let ab = b.b - b.a;
                let len2 = ab.length_squared();
                let t = if len2 > 0.0 {
                    ((p - b.a).dot(ab) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let near = b.a + ab * t;
                ((p - near).length(), b.joint, near)
            })
            .collect();
        cand.sort_by(|x, y| x.0.total_cmp(&y.0));
        let k = cand
            .iter()
            .position(|c| !tree.segment_hits(p, c.2, j as u32))?;
        let nearest = cand[k].0;
        let d = (nearest as f64).max(1e-6 * size);
        let mut ties = vec![cand[k].1];
        ties.extend(
            cand[k + 1..]
                .iter()
                .take_while(|c| ((c.0 - nearest) as f64) <= 1e-6 * size)
                .filter(|c| !tree.segment_hits(p, c.2, j as u32))
                .map(|c| c.1),
        );
        let share = 1.0 / ties.len() as f64;
        Some((
            options.c / (d * d),
            ties.into_iter().map(|t| (t, share)).collect(),
        ))
    };
    // A hundred steps for the progress bar; each on all cores (feature `parallel`).
    let step = (n / 100).max(1);
    for start in (0..n).step_by(step) {
        progress(HeatPhase::Visibility, start as f32 / n as f32);
        let end = (start + step).min(n);
        let found = crate::parallel::map_range(start..end, n >= PARALLEL_VERTICES, visible_bones);
        for (j, found) in (start..end).zip(found) {
            match found {
                Some((h, t)) => {
                    heat[j] = h;
                    target[j] = t;
                    sees.insert(piece[j], true);
                }
                None => {
                    report.blind_vertices += usize::from(j < original);
                    sees.entry(piece[j]).or_insert(false);
                }
            }
        }
    }
    let mut roots: Vec<u32> = piece.clone();
    roots.sort_unstable();
    roots.dedup();
    report.pieces = roots.len();
    let solved = |j: usize| sees.get(&piece[j]).copied().unwrap_or(false);
    for r in &roots {
        if !sees.get(r).copied().unwrap_or(false) {
            report
                .blind_pieces
                .push(piece[..original].iter().filter(|&&p| p == *r).count());
        }
    }

    lap(&mut report.timings.visibility);
    progress(HeatPhase::Factorisation, 0.0);
    // The system -L_cot + M H, with the vertices of blind pieces decoupled (identity).
    let mut diag = vec![0.0f64; n];
    let mut trip: Vec<Triplet<usize, usize, f64>> = Vec::with_capacity(2 * edges.edges.len() + n);
    for (&(i, j), &wij) in edges.edges.iter().zip(&cot.weights) {
        let (i, j) = (i as usize, j as usize);
        if !solved(i) {
            continue;
        }
        diag[i] += wij;
        diag[j] += wij;
        trip.push(Triplet {
            row: i,
            col: j,
            val: -wij,
        });
        trip.push(Triplet {
            row: j,
            col: i,
            val: -wij,
        });
    }
    for j in 0..n {
        let d = if solved(j) {
            diag[j] + area[j] * heat[j]
        } else {
            1.0
        };
        // A vertex without area or heat would make the matrix singular: a tiny anchor.
        trip.push(Triplet {
            row: j,
            col: j,
            val: d + 1e-12 * (d.abs() + 1.0),
        });
    }
    let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trip)
        .map_err(|e| HeatError::Solver(format!("{e:?}")))?;
    let llt = a
        .sp_cholesky(Side::Lower)
        .map_err(|e| HeatError::Solver(format!("{e:?}")))?;
    lap(&mut report.timings.factorisation);
    progress(HeatPhase::Solves, 0.0);
    let joints = skeleton.len();
    let mut rhs = Mat::<f64>::zeros(n, joints);
    for j in 0..n {
        if solved(j) {
            for &(joint, share) in &target[j] {
                rhs[(j, joint)] += area[j] * heat[j] * share;
            }
        }
    }
    llt.solve_in_place(rhs.as_mut());

    // Distance weights for blind pieces and for vertices that end with nothing.
    let fallback = if report.blind_pieces.is_empty() && mesh.num_vertices() > 0 {
        None
    } else {
        Some(distance_weights_at(
            &welded,
            skeleton,
            joint_positions,
            4.0,
            options.influences,
        )?)
    };
    let nearest = |j: usize| -> Vec<(u32, f32)> {
        match &fallback {
            Some(f) => f
                .vertex(j)
                .filter(|x| x.1 > 0.0)
                .map(|(k, v)| (k as u32, v))
                .collect(),
            None => {
                let p = pos[j].as_vec3();
                let b = bones
                    .iter()
                    .min_by(|x, y| x.distance(p).total_cmp(&y.distance(p)))
                    .expect("a skeleton with bones");
                vec![(b.joint as u32, 1.0)]
            }
        }
    };
    let per_welded: Vec<Vec<(u32, f32)>> = (0..original)
        .map(|j| {
            if !solved(j) {
                return nearest(j);
            }
            let row: Vec<(u32, f32)> = (0..joints)
                .map(|i| (i as u32, rhs[(j, i)].max(0.0) as f32))
                .filter(|&(_, v)| v >= options.prune)
                .collect();
            if row.is_empty() {
                nearest(j)
            } else {
                row
            }
        })
        .collect();
    let weights = SkinWeights::from_influences(
        options.influences,
        joints,
        rep.iter().map(|&r| per_welded[r as usize].clone()),
    )?;
    lap(&mut report.timings.solves);
    Ok((weights, report))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builtin::cylinder;

    #[test]
    fn subdivision_keeps_the_surface_closed_oriented_and_in_place() {
        let c = cylinder(9, 12);
        let mut pos: Vec<DVec3> = c.mesh.positions.iter().map(|p| p.as_dvec3()).collect();
        let tris: Vec<[u32; 3]> = c.mesh.triangles().collect();
        let fine = subdivide(&mut pos, &tris);
        assert_eq!(fine.len(), 4 * tris.len());
        // V' = V + E for a closed surface: each edge gets one midpoint.
        let edges = 3 * tris.len() / 2;
        assert_eq!(pos.len(), c.mesh.num_vertices() + edges);
        let m = Mesh::new(
            pos.iter().map(|p| p.as_vec3()).collect(),
            fine.iter().flatten().copied().collect(),
        )
        .unwrap();
        assert!(m.edges().is_closed_manifold());
        assert_eq!(m.euler_characteristic(), c.mesh.euler_characteristic());
        assert!((m.volume() - c.mesh.volume()).abs() < 1e-5 * c.mesh.volume());
    }

    #[test]
    fn cylinder_heat_weights_are_valid_and_follow_the_bones() {
        let c = cylinder(41, 24);
        let (w, report) = heat_weights(&c.mesh, &c.skeleton, &HeatOptions::default()).unwrap();
        w.validate(c.skeleton.len()).unwrap();
        assert_eq!(report.pieces, 1);
        assert!(report.blind_pieces.is_empty());
        let n = c.mesh.num_vertices();
        assert_eq!(
            w.vertex(n - 2).next().unwrap().0,
            0,
            "bottom cap centre: bone0"
        );
        assert_eq!(
            w.vertex(n - 1).next().unwrap().0,
            1,
            "top cap centre: bone1"
        );
        // The middle ring mixes the two bones.
        let v = c.middle_ring[0] as usize;
        let inf: Vec<(usize, f32)> = w.vertex(v).filter(|x| x.1 > 0.0).collect();
        assert!(inf.len() >= 2 && inf[0].1 < 0.9, "{inf:?}");
    }

    #[test]
    fn units_do_not_matter_and_floating_pieces_are_handled() {
        let c = cylinder(21, 16);
        let (w1, _) = heat_weights(&c.mesh, &c.skeleton, &HeatOptions::default()).unwrap();
        let mut big = c.mesh.clone();
        for p in &mut big.positions {
            *p *= 100.0;
        }
        let (w2, _) =
            heat_weights(&big, &c.skeleton.scaled(100.0), &HeatOptions::default()).unwrap();
        for (a, b) in w1.weights().iter().zip(w2.weights()) {
            assert!((a - b).abs() < 1e-3, "{a} vs {b}");
        }
        // Two pieces: the cylinder and a far copy of it.
        let mut two = c.mesh.clone();
        let k = two.num_vertices() as u32;
        two.positions.extend(
            c.mesh
                .positions
                .iter()
                .map(|p| *p + Vec3::new(10.0, 0.0, 0.0)),
        );
        two.indices.extend(c.mesh.indices.iter().map(|i| i + k));
        two.compute_normals();
        let (w, report) = heat_weights(&two, &c.skeleton, &HeatOptions::default()).unwrap();
        w.validate(c.skeleton.len()).unwrap();
        assert_eq!(report.pieces, 2);
    }
}
