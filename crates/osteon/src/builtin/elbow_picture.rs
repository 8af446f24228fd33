//! Wrinkles on a real-looking limb: the walker's generated body ([`crate::rig::body`],
//! rigged by bone heat), its left elbow bent, drawn without and with the wrinkles that
//! [`crate::deform::wrinkles`] raises across the inside of the elbow.

use super::mesh_picture::{meshes_picture_from, PictureMesh};
use crate::deform::wrinkles::{across_joint, bend_direction, Wrinkles};
use crate::mesh::Mesh;
use crate::skin::{Method, Rig};
use glam::{Mat4, Quat, Vec3};

/// The bend of the picture, degrees.
const BEND: f32 = 75.0;

/// The walker's body with its left elbow bent: what the picture shows and the tests
/// measure.
pub struct ElbowBend {
    /// The body at rest.
    pub rest: Mesh,
    /// Skinned by LBS, without wrinkles.
    pub plain: Mesh,
    /// The same with the wrinkles raised (normals recomputed).
    pub wrinkled: Mesh,
    /// The curve across the inside of the elbow (vertex indices of all three meshes).
    pub wrinkle: crate::deform::Wrinkle,
    /// The elbow joint, where the pose puts it.
    pub elbow: Vec3,
    /// The upper arm's length.
    pub upper_arm: f32,
}

impl ElbowBend {
    /// The walker's generated body (bone heat weights) with `LeftForeArm` folded
    /// forward by `degrees` and a curve of `waves` folds across its inside. The error
    /// is the rigging's, should the body not rig.
    pub fn new(degrees: f32, waves: usize) -> Result<ElbowBend, String> {
        let text = |e: &dyn std::fmt::Display| e.to_string();
        let skeleton = super::walker().skeleton().clone();
        // Finer than the default body, so that the folds have vertices to rise on.
        let body = crate::rig::BodyOptions {
            resolution: 160,
            ..Default::default()
        };
        let (mesh, weights, _) =
            crate::rig::rigged_body(&skeleton, &body, &Default::default()).map_err(|e| text(&e))?;
        let elbow = skeleton
            .find("LeftForeArm")
            .ok_or("the walker has a LeftForeArm")?;
        // The rest pose, then the forearm folded forward (negative X on this hinge).
        let rest = crate::Pose::rest(&skeleton);
        let mut bent = rest.clone();
        bent.rotations[elbow] *= Quat::from_rotation_x(-degrees.to_radians());
        let two = crate::Clip::new(
            skeleton.clone(),
            1.0,
            [rest.rotations.clone(), bent.rotations.clone()].concat(),
            [rest.translations.clone(), bent.translations.clone()].concat(),
        )
        .map_err(|e| text(&e))?;
        let inside = bend_direction(&skeleton, Mat4::IDENTITY, &two, elbow)
            .ok_or("the elbow does not bend by 5 degrees")?;
        let joints = crate::rig::rest_positions(&skeleton);
        let wrinkle =
            across_joint(&mesh, &skeleton, &joints, elbow, inside, waves).map_err(|e| text(&e))?;
        let inverse_bind = crate::skin::rest_inverse_bind(&skeleton);
        let rig = Rig {
            mesh: &mesh,
            weights: &weights,
            skeleton: &skeleton,
            inverse_bind: &inverse_bind,
            root: Mat4::IDENTITY,
        };
        let plain = rig
            .deform(bent.as_ref(), Method::Lbs)
            .map_err(|e| text(&e))?;
        let w =
            Wrinkles::new(&mesh.positions, std::slice::from_ref(&wrinkle)).map_err(|e| text(&e))?;
        let mut wrinkled = plain.clone();
        w.apply(&mut wrinkled.positions, &plain.normals)
            .map_err(|e| text(&e))?;
        wrinkled.compute_normals();
        let mut model = vec![Mat4::IDENTITY; skeleton.len()];
        crate::forward_kinematics(&skeleton, bent.as_ref(), &mut model).map_err(|e| text(&e))?;
        let parent = skeleton.parent(elbow).unwrap_or(0);
        Ok(ElbowBend {
            rest: mesh,
            plain,
            wrinkled,
            wrinkle,
            elbow: model[elbow].w_axis.truncate(),
            upper_arm: (joints[elbow] - joints[parent]).length(),
        })
    }
}

/// The elbow picture (720 x 360 PNG: the elbow bent 75 degrees, left without, right
/// with three folds, cut to a ball around the elbow and seen from the character's
/// left, a little in front and above) and the whole wrinkled body.
pub fn elbow_wrinkle_picture() -> Result<(Vec<u8>, Mesh), String> {
    let e = ElbowBend::new(BEND, 3)?;
    let reach = 0.55 * e.upper_arm;
    let (a, b) = (
        around(&e.plain, e.elbow, reach),
        around(&e.wrinkled, e.elbow, reach),
    );
    let skin = |m: &Mesh| vec![[225u8, 180, 150]; m.num_vertices()];
    let (ca, cb) = (skin(&a), skin(&b));
    let sides: [PictureMesh<'_>; 2] = [
        (&a.positions, &a.indices, &ca),
        (&b.positions, &b.indices, &cb),
    ];
    // From the character's left, a little in front and above: the folds in profile.
    let view = Mat4::from_rotation_x(0.35) * Mat4::from_rotation_y(-1.3);
    Ok((meshes_picture_from(&sides, 720, 360, view), e.wrinkled))
}

/// The triangles of `m` with every corner within `r` of `c`, as their own mesh.
pub(crate) fn around(m: &Mesh, c: Vec3, r: f32) -> Mesh {
    around_kept(m, c, r).0
}

/// [`around`] with, for each vertex kept, its index in `m`.
pub(crate) fn around_kept(m: &Mesh, c: Vec3, r: f32) -> (Mesh, Vec<u32>) {
    let mut map = vec![u32::MAX; m.num_vertices()];
    let mut out = Mesh::default();
    let mut kept = Vec::new();
    for t in m.triangles() {
        if t.iter().all(|&i| m.positions[i as usize].distance(c) < r) {
            for &i in &t {
                if map[i as usize] == u32::MAX {
                    map[i as usize] = out.positions.len() as u32;
                    out.positions.push(m.positions[i as usize]);
                    kept.push(i);
                }
                out.indices.push(map[i as usize]);
            }
        }
    }
    (out, kept)
}
