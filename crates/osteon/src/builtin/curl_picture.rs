//! An arm curl with muscles: the walker's generated body (bone heat weights) with
//! the humanoid muscles of [`crate::deform::muscles`], its left forearm folded up; the
//! biceps shortens, swells to keep its volume, and lifts the skin over it.

use super::elbow_picture::{around, around_kept};
use super::mesh_picture::{heat_color, meshes_picture_from, PictureMesh};
use crate::deform::muscles::{humanoid_muscles, Muscles};
use crate::mesh::Mesh;
use crate::skeleton::Skeleton;
use crate::skin::{Method, Rig, SkinWeights};
use glam::{Mat4, Quat, Vec3};

/// The bend of the picture, degrees.
const BEND: f32 = 110.0;

/// The walker's body with muscles, ready to curl.
pub struct ArmCurl {
    pub skeleton: Skeleton,
    pub rest: Mesh,
    pub weights: SkinWeights,
    pub inverse_bind: Vec<Mat4>,
    pub muscles: Muscles,
    /// The left elbow joint.
    pub elbow: usize,
}

impl ArmCurl {
    pub fn new() -> Result<ArmCurl, String> {
        let text = |e: &dyn std::fmt::Display| e.to_string();
        let skeleton = super::walker().skeleton().clone();
        let body = crate::rig::BodyOptions {
            resolution: 128,
            ..Default::default()
        };
        let (mut rest, weights, _) =
            crate::rig::rigged_body(&skeleton, &body, &Default::default()).map_err(|e| text(&e))?;
        rest.compute_normals();
        let joints = crate::rig::rest_positions(&skeleton);
        let placed =
            humanoid_muscles(&skeleton, &joints, &rest, &weights, Vec3::Z).map_err(|e| text(&e))?;
        let muscles =
            Muscles::new(placed, &rest.positions, skeleton.len()).map_err(|e| text(&e))?;
        let elbow = skeleton
            .find("LeftForeArm")
            .ok_or("the walker has a LeftForeArm")?;
        let inverse_bind = crate::skin::rest_inverse_bind(&skeleton);
        Ok(ArmCurl {
            skeleton,
            rest,
            weights,
            inverse_bind,
            muscles,
            elbow,
        })
    }

    /// The rest pose with the left forearm folded forward and up by `degrees`.
    pub fn pose(&self, degrees: f32) -> crate::Pose {
        let mut p = crate::Pose::rest(&self.skeleton);
        p.rotations[self.elbow] *= Quat::from_rotation_x(-degrees.to_radians());
        p
    }

    pub fn rig(&self) -> Rig<'_> {
        Rig {
            mesh: &self.rest,
            weights: &self.weights,
            skeleton: &self.skeleton,
            inverse_bind: &self.inverse_bind,
            root: Mat4::IDENTITY,
        }
    }

    /// The palette, the mesh skinned by LBS, and the same with the muscles' push.
    pub fn curl(&self, degrees: f32) -> Result<(Vec<Mat4>, Mesh, Mesh), String> {
        let text = |e: &dyn std::fmt::Display| e.to_string();
        let rig = self.rig();
        let pose = self.pose(degrees);
        let palette = rig.palette(pose.as_ref()).map_err(|e| text(&e))?;
        let plain = rig
            .deform(pose.as_ref(), Method::Lbs)
            .map_err(|e| text(&e))?;
        let mut muscled = plain.clone();
        self.muscles
            .apply(&palette, &mut muscled.positions, &plain.normals)
            .map_err(|e| text(&e))?;
        muscled.compute_normals();
        Ok((palette, plain, muscled))
    }
}

/// The curl picture (720 x 360 PNG: the left arm curled 110 degrees by LBS, without
/// muscles (left) and with them (right, coloured by how far the skin rose: red at
/// the most), seen from the character's left) and the muscled body.
pub fn curl_picture() -> Result<(Vec<u8>, Mesh), String> {
    let c = ArmCurl::new()?;
    let (_, plain, muscled) = c.curl(BEND)?;
    let shoulder = c.skeleton.parent(c.elbow).ok_or("the elbow has a parent")?;
    let mut model = vec![Mat4::IDENTITY; c.skeleton.len()];
    crate::forward_kinematics(&c.skeleton, c.pose(BEND).as_ref(), &mut model)
        .map_err(|e| e.to_string())?;
    let (s, e) = (
        model[shoulder].w_axis.truncate(),
        model[c.elbow].w_axis.truncate(),
    );
    let centre = (s + e) * 0.5;
    let reach = 1.1 * (e - s).length();
    let rise: Vec<f32> = muscled
        .positions
        .iter()
        .zip(&plain.positions)
        .map(|(a, b)| (*a - *b).length())
        .collect();
    let top = rise.iter().copied().fold(1e-9f32, f32::max);
    let a = around(&plain, centre, reach);
    let (b, kept) = around_kept(&muscled, centre, reach);
    let ca = vec![[225u8, 180, 150]; a.num_vertices()];
    let cb: Vec<[u8; 3]> = kept
        .iter()
        .map(|&i| heat_color(rise[i as usize] / top))
        .collect();
    let sides: [PictureMesh<'_>; 2] = [
        (&a.positions, &a.indices, &ca),
        (&b.positions, &b.indices, &cb),
    ];
    let view = Mat4::from_rotation_x(0.2) * Mat4::from_rotation_y(-1.4);
    Ok((meshes_picture_from(&sides, 720, 360, view), muscled))
}
