//! Clips made by code: demos, examples and test subjects that need no file.

mod blend_shapes;
mod curl_picture;
mod cylinder;
mod elbow_picture;
mod jiggle_picture;
mod mesh_picture;
mod robot;
mod skeleton_picture;
mod twist_picture;
mod walker;

pub use blend_shapes::blend_shapes;
pub use curl_picture::{curl_picture, ArmCurl};
pub use cylinder::{cylinder, SkinnedCylinder};
pub use elbow_picture::{elbow_wrinkle_picture, ElbowBend};
pub use jiggle_picture::{jiggle_mesh, jiggle_picture, jiggle_trace};
pub use mesh_picture::{fit_picture, heat_color, label_color, meshes_picture, PictureMesh};
pub use robot::robot;
pub use skeleton_picture::skeleton_picture;
pub use twist_picture::{blend_shapes_picture, lattice_picture, twist_picture, wrinkle_picture};
pub use walker::walker;

use crate::channels::ChannelLayout;
use crate::skeleton::JointDef;
use glam::Vec3;

/// Builds a joint list one joint at a time; each call returns the new joint's index.
#[derive(Default)]
struct Builder {
    joints: Vec<JointDef>,
}

impl Builder {
    fn joint(
        &mut self,
        name: &str,
        parent: Option<usize>,
        offset: [f32; 3],
        channels: ChannelLayout,
    ) -> usize {
        self.joints
            .push(JointDef::new(name, parent, Vec3::from(offset)).with_channels(channels));
        self.joints.len() - 1
    }

    fn end(&mut self, parent: usize, offset: [f32; 3]) {
        let name = format!("{}_end", self.joints[parent].name);
        self.joints
            .push(JointDef::end_site(name, parent, Vec3::from(offset)));
    }
}
