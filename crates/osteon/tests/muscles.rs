//! Muscles: volumes constant over a clip and a curl (measured on their meshed
//! surfaces, not by the formula that keeps them), thicker when shorter, the skin
//! lifted over a swelling muscle and nowhere else, placement on several naming
//! conventions, the JSON file, refusals.

mod common;

use osteon::builtin::ArmCurl;
use osteon::deform::muscles::{humanoid_muscles, Attachment, Muscle, Muscles, Shape};
use osteon::glam::{Mat4, Vec3};

fn curl() -> &'static ArmCurl {
    static C: std::sync::OnceLock<ArmCurl> = std::sync::OnceLock::new();
    C.get_or_init(|| ArmCurl::new().unwrap())
}

#[test]
fn every_muscle_keeps_its_volume_through_a_walk_and_a_curl() {
    let c = curl();
    assert_eq!(
        c.muscles.muscles.len(),
        18,
        "nine muscles a side on the walker"
    );
    let rig = c.rig();
    let rest = vec![Mat4::IDENTITY; c.skeleton.len()];
    let walk = osteon::builtin::walker();
    let mut palettes: Vec<Vec<Mat4>> = (0..walk.num_frames())
        .map(|f| rig.palette(walk.frame(f)).unwrap())
        .collect();
    for d in [30.0, 60.0, 90.0, 120.0, 140.0] {
        palettes.push(rig.palette(c.pose(d).as_ref()).unwrap());
    }
    for m in &c.muscles.muscles {
        let v0 = m.surface(&rest, 96, 64).volume();
        // The meshed rest volume against π R² L k (to the meshing's error).
        assert!(
            (v0 / m.rest_volume() - 1.0).abs() < 0.01,
            "{}: meshed {v0} against {}",
            m.name,
            m.rest_volume()
        );
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        let (mut short, mut long) = (f32::INFINITY, 0.0f32);
        for p in &palettes {
            let v = m.surface(p, 96, 64).volume();
            lo = lo.min(v / v0);
            hi = hi.max(v / v0);
            let posed = m.posed(p);
            let l = (posed.insertion - posed.origin).length();
            short = short.min(l);
            long = long.max(l);
        }
        assert!(
            lo > 0.99 && hi < 1.01,
            "{}: volume {lo}-{hi} of its rest",
            m.name
        );
        // It changed length in this motion (else the test says nothing about it).
        if m.name.starts_with("biceps_l") {
            assert!(
                short < 0.85 * m.rest_length(),
                "the left biceps shortens in the curl: {short} of {}",
                m.rest_length()
            );
        }
        let _ = long;
    }
}

#[test]
fn a_shorter_muscle_is_thicker_and_lifts_the_skin_over_it_only() {
    let c = curl();
    let biceps = c
        .muscles
        .muscles
        .iter()
        .position(|m| m.name == "biceps_l")
        .unwrap();
    let m = &c.muscles.muscles[biceps];
    let (palette, plain, muscled) = c.curl(110.0).unwrap();
    let p = m.posed(&palette);
    let l = (p.insertion - p.origin).length();
    assert!(l < m.rest_length() && p.radius > m.radius);
    // R = R₀ √(L₀/L): π R² L is the rest's.
    assert!(
        ((p.radius * p.radius * l) / (m.radius * m.radius * m.rest_length()) - 1.0).abs() < 1e-4
    );
    println!(
        "left biceps at 110 degrees: {:.1} % shorter, {:.1} % thicker",
        100.0 * (1.0 - l / m.rest_length()),
        100.0 * (p.radius / m.radius - 1.0)
    );
    // The skin rises along its normal, never more than the belly grew.
    let grew = p.radius - m.radius;
    let mut top = 0.0f32;
    let mut moved = 0;
    for (v, (a, b)) in muscled.positions.iter().zip(&plain.positions).enumerate() {
        let d = *a - *b;
        let rise = d.length();
        if rise > 0.0 {
            moved += 1;
            // Along the skinned normal, outward (where the rise is above rounding).
            assert!(
                rise < 1e-3 || d.normalize().dot(plain.normals[v]) > 0.999,
                "vertex {v} moved {d} off its normal {}",
                plain.normals[v]
            );
        }
        top = top.max(rise);
    }
    println!(
        "the skin rises up to {:.1} % of the biceps' rest radius",
        100.0 * top / m.radius
    );
    // Several muscles swell in this pose (the biceps most); none lifts skin by more
    // than its own growth.
    let most = c
        .muscles
        .muscles
        .iter()
        .map(|m| m.posed(&palette).radius - m.radius)
        .fold(0.0f32, f32::max);
    assert!(
        top > 0.5 * grew && top <= most * 1.0001 + 1e-6,
        "rose {top}, the biceps grew {grew}, the most {most}"
    );
    // Only skin near a muscle moves: a small part of the body.
    assert!(
        moved > 20 && moved < c.rest.num_vertices() / 5,
        "{moved} vertices moved"
    );
    // The back of the upper arm (behind the bone, away from the biceps) stays put
    // when only the biceps grows: apply the biceps alone.
    let alone = Muscles::new(vec![m.clone()], &c.rest.positions, c.skeleton.len()).unwrap();
    let mut only = plain.positions.clone();
    alone.apply(&palette, &mut only, &plain.normals).unwrap();
    let shoulder = c.skeleton.parent(c.elbow).unwrap();
    let joints = osteon::rig::rest_positions(&c.skeleton);
    let (s, e) = (joints[shoulder], joints[c.elbow]);
    for (v, x) in c.rest.positions.iter().enumerate() {
        let t = (*x - s).dot(e - s) / (e - s).length_squared();
        let behind = (*x - (s + (e - s) * t)).dot(Vec3::Z) < 0.0;
        if (0.2..0.8).contains(&t) && behind {
            assert_eq!(
                only[v], plain.positions[v],
                "vertex {v} behind the upper arm moved"
            );
        }
    }
}

#[test]
fn placed_on_the_skeletons_of_real_capture_by_their_names() {
    let Some(data) = common::shared_data() else {
        return;
    };
    for (file, expected) in [("cmu_01_03.bvh", 18), ("games105_walk_forward.bvh", 18)] {
        let clip = osteon::io::bvh::read_bvh(data.join("bvh").join(file))
            .unwrap()
            .clip;
        let sk = clip.skeleton();
        let (body, weights, _) =
            osteon::rig::rigged_body(sk, &Default::default(), &Default::default()).unwrap();
        let joints = osteon::rig::rest_positions(sk);
        let placed = humanoid_muscles(sk, &joints, &body, &weights, Vec3::Z).unwrap();
        assert_eq!(
            placed.len(),
            expected,
            "{file}: {:?}",
            placed.iter().map(|m| &m.name).collect::<Vec<_>>()
        );
        // Each sits inside the body: its belly within the limb it lies on.
        let height = body.bounds().map(|(lo, hi)| hi.y - lo.y).unwrap();
        for m in &placed {
            assert!(
                m.radius > 0.005 * height && m.radius < 0.06 * height,
                "{file} {}: radius {}",
                m.name,
                m.radius
            );
        }
        let bound = Muscles::new(placed, &body.positions, sk.len()).unwrap();
        assert!(bound.bound() > 100);
    }
}

#[test]
fn the_muscle_file_reads_back_and_refuses_mistakes() {
    let c = curl();
    let json = c.muscles.to_json(&c.skeleton).to_string();
    let back = Muscles::from_json(&json, &c.skeleton).unwrap();
    assert_eq!(back, c.muscles.muscles);
    let bad = |text: &str, says: &str| {
        let e = Muscles::from_json(text, &c.skeleton).unwrap_err();
        assert!(e.contains(says), "{text}: {e}");
    };
    bad("{", "line 1, column 1");
    bad("{\"m\": []}", "\"muscles\"");
    bad(
        r#"{"muscles": [{"radius": 1, "falloff": 1, "origin": {"joint": "Nope", "point": [0,0,0]}, "insertion": {"joint": "Hips", "point": [0,1,0]}}]}"#,
        "no joint \"Nope\"",
    );
    bad(
        r#"{"muscles": [{"radius": 1, "falloff": 1, "origin": {"joint": "Hips", "point": [0,0]}, "insertion": {"joint": "Hips", "point": [0,1,0]}}]}"#,
        "[x, y, z]",
    );
    bad(
        r#"{"muscles": [{"falloff": 1, "origin": {"joint": "Hips", "point": [0,0,0]}, "insertion": {"joint": "Hips", "point": [0,1,0]}}]}"#,
        "\"radius\"",
    );
    bad(
        r#"{"muscles": [{"shape": "cube", "radius": 1, "falloff": 1, "origin": {"joint": "Hips", "point": [0,0,0]}, "insertion": {"joint": "Hips", "point": [0,1,0]}}]}"#,
        "cube",
    );
    let m = |radius: f32, b: Vec3, joint: usize| Muscle {
        name: "m".into(),
        origin: Attachment {
            joint: 0,
            point: Vec3::ZERO,
        },
        insertion: Attachment { joint, point: b },
        radius,
        shape: Shape::Ellipsoid,
        falloff: 0.1,
    };
    assert!(Muscles::new(vec![m(0.0, Vec3::Y, 0)], &[], 1).is_err());
    assert!(Muscles::new(vec![m(0.1, Vec3::ZERO, 0)], &[], 1).is_err());
    assert!(Muscles::new(vec![m(0.1, Vec3::Y, 3)], &[], 1).is_err());
    let ok = Muscles::new(vec![m(0.1, Vec3::Y, 0)], &[Vec3::new(0.15, 0.5, 0.0)], 1).unwrap();
    assert_eq!(ok.bound(), 1);
    let mut p = vec![Vec3::ZERO];
    assert!(ok.apply(&[], &mut p, &[Vec3::X]).is_err());
    assert!(ok.apply(&[Mat4::IDENTITY], &mut p, &[]).is_err());
}
