//! Bodies around the real skeletons: closed, consistently oriented, enclosing the
//! joints.

mod common;

use osteon::io::bvh::read_bvh;
use osteon::rig::{body, BodyOptions};

#[test]
fn bodies_around_real_skeletons_are_closed_manifolds() {
    for path in common::real_bvh_files() {
        let clip = read_bvh(&path).unwrap().clip;
        let m = body(
            clip.skeleton(),
            &BodyOptions {
                resolution: 64,
                thickness: 1.0,
            },
        )
        .unwrap();
        let e = m.edges();
        assert!(e.is_closed_manifold(), "{}: {e:?}", path.display());
        assert!(m.volume() > 0.0, "{}: triangles face out", path.display());
        // The rest-pose bounding box of the body holds every joint.
        let (lo, hi) = m.bounds().unwrap();
        let rest = osteon::Pose::rest(clip.skeleton());
        let mut model = vec![glam::Mat4::IDENTITY; clip.num_joints()];
        osteon::forward_kinematics(clip.skeleton(), rest.as_ref(), &mut model).unwrap();
        for mm in &model {
            let p = mm.w_axis.truncate();
            assert!(
                p.cmpge(lo - 1e-3).all() && p.cmple(hi + 1e-3).all(),
                "{}: joint at {p} outside the body's box",
                path.display()
            );
        }
    }
}
