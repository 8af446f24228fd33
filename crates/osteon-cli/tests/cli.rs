//! The `osteon` command as a user runs it: exit codes, output formats, messages.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn osteon(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_osteon"))
        .args(args)
        .output()
        .expect("the osteon binary runs")
}

fn data(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("osteon-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn fk_json(args: &[&str]) -> (Vec<String>, Vec<[f64; 3]>) {
    let o = osteon(args);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let names = v["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap().to_string())
        .collect();
    let pos = v["positions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let p = p.as_array().unwrap();
            [
                p[0].as_f64().unwrap(),
                p[1].as_f64().unwrap(),
                p[2].as_f64().unwrap(),
            ]
        })
        .collect();
    (names, pos)
}

fn close(a: [f64; 3], b: [f64; 3]) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-3)
}

#[test]
fn info_shows_tree_channels_frames_and_warnings() {
    let o = osteon(&["info", &data("lecture_arm.bvh")]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.contains("joints: 4 (+ 2 end sites)"), "{out}");
    assert!(out.contains("frames: 3 at 3.0000 fps"), "{out}");
    assert!(
        out.contains("AvantBras offset (80.000, 0.000, 0.000) channels 1: Zrotation"),
        "{out}"
    );
    assert!(out.contains("PinceBas_end (end site)"), "{out}");
    let o = osteon(&["info", &data("extra_frames.bvh")]);
    let (out, _) = text(&o);
    assert!(out.contains("declares 2 frames, the file has 3"), "{out}");
    let o = osteon(&["info", &data("root_offset_positions.bvh")]);
    assert!(text(&o)
        .0
        .contains("joint 'Hips' has position channels and a non-zero OFFSET"));
}

#[test]
fn fk_json_at_a_frame_and_between_frames() {
    let (names, pos) = fk_json(&[
        "fk",
        &data("lecture_arm.bvh"),
        "--frame",
        "1",
        "--format",
        "json",
    ]);
    assert_eq!(names[0], "Bras");
    assert_eq!(names[5], "PinceBas_end");
    assert!(close(pos[1], [20.0, 100.0, 0.0]), "{:?}", pos[1]);
    // Halfway between frame 0 (0°) and frame 1 (90°): 45°, by slerp.
    let (_, pos) = fk_json(&[
        "fk",
        &data("lecture_arm.bvh"),
        "--time",
        "0.166665",
        "--format",
        "json",
    ]);
    let h = 80.0 * std::f64::consts::FRAC_1_SQRT_2;
    assert!(close(pos[1], [20.0 + h, 20.0 + h, 0.0]), "{:?}", pos[1]);
}

#[test]
fn fk_csv_has_a_header_and_a_row_per_joint() {
    let o = osteon(&["fk", &data("multi_root.bvh"), "--frame", "1"]);
    let (out, _) = text(&o);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "joint,x,y,z");
    assert_eq!(lines.len(), 6);
    assert_eq!(lines[1], "A,4,5,6");
}

#[test]
fn fk_refuses_frames_and_times_outside_the_clip() {
    let o = osteon(&["fk", &data("lecture_arm.bvh"), "--frame", "3"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o)
        .1
        .contains("frame 3 does not exist: the clip has 3 frames"));
    let o = osteon(&["fk", &data("lecture_arm.bvh"), "--time", "5"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("outside the clip"));
}

#[test]
fn examples_convert_and_read_back() {
    let dir = scratch("convert");
    let robot = dir.join("robot.bvh");
    let o = osteon(&["example", "robot", robot.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o).1);
    let clip = osteon::io::bvh::read_bvh(&robot).unwrap().clip;
    assert_eq!(
        clip.skeleton().names()[..3],
        ["Bras", "AvantBras", "PinceHaut"]
    );
    assert_eq!(clip.num_frames(), 121);

    let fast = dir.join("robot60.bvh");
    let o = osteon(&[
        "convert",
        robot.to_str().unwrap(),
        fast.to_str().unwrap(),
        "--fps",
        "60",
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let c60 = osteon::io::bvh::read_bvh(&fast).unwrap().clip;
    assert_eq!(c60.num_frames(), 241);
    assert_eq!(c60.frame_time(), 1.0 / 60.0);
    assert_eq!(c60.skeleton().names(), clip.skeleton().names());
    // Every other frame of the 60 fps clip is a frame of the original.
    let v30 = clip.channel_values();
    let v60 = c60.channel_values();
    for (a, b) in v30.chunks(4).zip(v60.chunks(4).step_by(2)) {
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() < 1e-3, "{x} vs {y}");
        }
    }

    let cut = dir.join("cut.bvh");
    let o = osteon(&[
        "convert",
        robot.to_str().unwrap(),
        cut.to_str().unwrap(),
        "--start",
        "1",
        "--end",
        "2",
        "--scale",
        "0.01",
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let c = osteon::io::bvh::read_bvh(&cut).unwrap().clip;
    assert_eq!(c.num_frames(), 31);
    assert!((c.skeleton().offset(1).x - 0.8).abs() < 1e-6);
    assert_eq!(c.channel_values()[..4], v30[30 * 4..31 * 4]);

    let walker = dir.join("walker.bvh");
    assert!(osteon(&["example", "walker", walker.to_str().unwrap()])
        .status
        .success());
    let w = osteon::io::bvh::read_bvh(&walker).unwrap().clip;
    let joints = (0..w.num_joints())
        .filter(|&j| !w.skeleton().is_end_site(j))
        .count();
    assert_eq!(joints, 21);
}

#[test]
fn validate_lists_problems_with_line_and_column_and_fails() {
    let o = osteon(&[
        "validate",
        &data("lecture_arm.bvh"),
        &data("bad_value_count.bvh"),
        &data("nan_value.bvh"),
    ]);
    assert_eq!(o.status.code(), Some(1));
    // Problems on stderr; what was valid and the count on stdout.
    let (out, err) = text(&o);
    assert!(out.contains("lecture_arm.bvh: ok"), "{out}");
    assert!(
        err.contains("bad_value_count.bvh:34:1: frame line 2 has 3 values"),
        "{err}"
    );
    assert!(
        err.contains("bad_value_count.bvh:35:1: frame line 3 has 5 values"),
        "{err}"
    );
    assert!(
        err.contains("nan_value.bvh:34:3: expected a finite number, found 'nan'"),
        "{err}"
    );
    assert!(!out.contains("nan_value"), "{out}");
    assert!(out.contains("3 file(s), 2 invalid"), "{out}");
    let o = osteon(&[
        "validate",
        &data("lecture_arm.bvh"),
        &data("multi_root.bvh"),
    ]);
    assert_eq!(o.status.code(), Some(0));
}

#[test]
fn errors_go_to_stderr_with_file_line_and_column() {
    let o = osteon(&["info", &data("garbage_value.bvh")]);
    assert_eq!(o.status.code(), Some(1));
    let (out, err) = text(&o);
    assert!(out.is_empty());
    assert!(
        err.contains("garbage_value.bvh:33:5: expected a finite number, found '1.5x'"),
        "{err}"
    );
    let o = osteon(&["info", "/nonexistent/walk.bvh"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("/nonexistent/walk.bvh"));
}

#[test]
fn usage_errors_exit_2() {
    assert_eq!(osteon(&["fk"]).status.code(), Some(2));
    assert_eq!(
        osteon(&["example", "dragon", "x.bvh"]).status.code(),
        Some(2)
    );
    assert_eq!(osteon(&["frobnicate"]).status.code(), Some(2));
}

#[test]
fn a_failed_write_leaves_no_file() {
    let dir = scratch("nowrite");
    let missing = dir.join("no/such/dir/out.bvh");
    let o = osteon(&["example", "robot", missing.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(!Path::new(&missing).exists());
    let o = osteon(&[
        "convert",
        &data("lecture_arm.bvh"),
        dir.join("x.fbx").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("unsupported output format"));
}

fn shared(rel: &str) -> Option<String> {
    let dir = std::env::var("OSTEON_DATA").unwrap_or_else(|_| "../shared/data".into());
    let mut p = PathBuf::from(dir);
    if p.is_relative() {
        p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(p);
    }
    let f = p.join(rel);
    if f.is_file() {
        return Some(f.to_string_lossy().into_owned());
    }
    assert!(
        std::env::var("CI").map_or(true, |v| v != "true"),
        "{} missing under CI=true",
        f.display()
    );
    eprintln!("skipped: {} not found", f.display());
    None
}

#[test]
fn gltf_info_skin_and_convert() {
    let Some(fox) = shared("mesh/Fox.glb") else {
        return;
    };
    let o = osteon(&["info", &fox]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.contains("skin 0 'skin0': 24 joints"), "{out}");
    assert!(
        out.contains("animation 'Walk': 18 frames at 24.000 fps"),
        "{out}"
    );
    assert!(out.contains("1728 vertices, 576 triangles"), "{out}");

    let dir = scratch("gltf");
    let obj = dir.join("fox.obj");
    let o = osteon(&[
        "skin",
        &fox,
        "--clip",
        "Walk",
        "--time",
        "0.3",
        "--method",
        "dqs",
        "-o",
        obj.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let m = osteon::io::obj::read_obj(&obj).unwrap();
    assert_eq!(m.num_triangles(), 576);
    let frames = dir.join("frames");
    let o = osteon(&[
        "skin",
        &fox,
        "--clip",
        "1",
        "--frames",
        "-o",
        frames.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    assert_eq!(std::fs::read_dir(&frames).unwrap().count(), 18);
    let o = osteon(&["skin", &fox, "--clip", "Fly", "-o", obj.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("no animation \"Fly\""));

    // glTF clip to BVH and back to glTF.
    let bvh = dir.join("run.bvh");
    assert!(
        osteon(&["convert", &fox, bvh.to_str().unwrap(), "--clip", "Run"])
            .status
            .success()
    );
    let c = osteon::io::bvh::read_bvh(&bvh).unwrap().clip;
    assert_eq!(c.num_joints(), 24);
    let glb = dir.join("walker.glb");
    let walker = dir.join("walker.bvh");
    assert!(osteon(&["example", "walker", walker.to_str().unwrap()])
        .status
        .success());
    let o = osteon(&[
        "convert",
        walker.to_str().unwrap(),
        glb.to_str().unwrap(),
        "--fps",
        "30",
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let g = osteon::io::gltf::read_gltf(&glb).unwrap();
    assert_eq!(g.skins[0].animations[0].clip.num_frames(), 67);
}

#[test]
fn convert_with_a_mesh_skins_it_by_distance() {
    let dir = scratch("mesh");
    let c = osteon::builtin::cylinder(21, 16);
    let obj = dir.join("tube.obj");
    osteon::io::obj::write_obj(&obj, &c.mesh).unwrap();
    // A BVH of the cylinder's skeleton bending at its middle joint.
    let clip = osteon::Clip::from_channels(
        osteon::Skeleton::new(vec![
            osteon::JointDef::new("bone0", None, osteon::glam::Vec3::ZERO)
                .with_channels(osteon::ChannelLayout::rotation(&[osteon::Axis::Z])),
            osteon::JointDef::new("bone1", Some(0), osteon::glam::Vec3::Y)
                .with_channels(osteon::ChannelLayout::rotation(&[osteon::Axis::Z])),
            osteon::JointDef::end_site("bone1_end", 1, osteon::glam::Vec3::Y),
        ])
        .unwrap(),
        0.1,
        vec![0.0, 0.0, 0.0, 45.0, 0.0, 90.0],
        osteon::PositionMode::Replace,
    )
    .unwrap();
    let bvh = dir.join("bend.bvh");
    osteon::io::bvh::write_bvh(&bvh, &clip).unwrap();
    let glb = dir.join("tube.glb");
    let o = osteon(&[
        "convert",
        bvh.to_str().unwrap(),
        glb.to_str().unwrap(),
        "--mesh",
        obj.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let g = osteon::io::gltf::read_gltf(&glb).unwrap();
    let (asset, skin) = g.character().unwrap();
    assert_eq!(asset.mesh.num_vertices(), c.mesh.num_vertices());
    assert_eq!(skin.animations[0].clip.num_frames(), 3);
    let o = osteon(&[
        "convert",
        bvh.to_str().unwrap(),
        dir.join("x.bvh").to_str().unwrap(),
        "--mesh",
        obj.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn body_wraps_a_skeleton_in_a_closed_mesh() {
    let dir = scratch("body");
    let obj = dir.join("robot_body.obj");
    let o = osteon(&[
        "body",
        &data("lecture_arm.bvh"),
        "--resolution",
        "48",
        "-o",
        obj.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    assert!(text(&o).1.contains("vertices"));
    let m = osteon::io::obj::read_obj(&obj).unwrap();
    assert!(m.edges().is_closed_manifold(), "{:?}", m.edges());
    let o = osteon(&[
        "body",
        &data("lecture_arm.bvh"),
        "--thickness",
        "0",
        "-o",
        obj.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn rig_a_body_and_re_rig_a_character() {
    let dir = scratch("rig");
    let walker = dir.join("walker.bvh");
    assert!(osteon(&["example", "walker", walker.to_str().unwrap()])
        .status
        .success());
    let glb = dir.join("walker.glb");
    let o = osteon(&[
        "rig",
        "--body",
        walker.to_str().unwrap(),
        "-o",
        glb.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    assert!(text(&o).1.contains("heat:") && text(&o).1.contains("factorisation"));
    let g = osteon::io::gltf::read_gltf(&glb).unwrap();
    let (asset, skin) = g.character().unwrap();
    asset
        .weights
        .as_ref()
        .unwrap()
        .validate(skin.skeleton.len())
        .unwrap();
    assert_eq!(skin.animations[0].clip.num_frames(), 133);
    // A mesh and a skeleton of different sizes: a clear error, then --fit.
    let obj = dir.join("body.obj");
    assert!(osteon(&[
        "body",
        walker.to_str().unwrap(),
        "-o",
        obj.to_str().unwrap()
    ])
    .status
    .success());
    let small = dir.join("small.bvh");
    assert!(osteon(&[
        "convert",
        walker.to_str().unwrap(),
        small.to_str().unwrap(),
        "--scale",
        "0.01"
    ])
    .status
    .success());
    let out = dir.join("x.glb");
    let o = osteon(&[
        "rig",
        obj.to_str().unwrap(),
        small.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).1.contains("use --scale (units) or --fit"),
        "{}",
        text(&o).1
    );
    let o = osteon(&[
        "rig",
        obj.to_str().unwrap(),
        small.to_str().unwrap(),
        "--fit",
        "--method",
        "distance",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let o = osteon(&[
        "rig",
        obj.to_str().unwrap(),
        small.to_str().unwrap(),
        "--scale",
        "100",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    // Re-rigging a glTF character keeps its clips.
    let Some(fox) = shared("mesh/Fox.glb") else {
        return;
    };
    let o = osteon(&[
        "rig",
        &fox,
        &fox,
        "--method",
        "heat",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let g = osteon::io::gltf::read_gltf(&out).unwrap();
    assert_eq!(g.skins[0].animations.len(), 3);
}

#[test]
fn elbow_example_writes_the_wrinkled_body_and_its_picture() {
    let d = scratch("elbow");
    let (obj, png) = (d.join("elbow.obj"), d.join("elbow.png"));
    let o = osteon(&[
        "example",
        "elbow",
        obj.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let body = osteon::io::obj::read_obj(&obj).unwrap();
    assert!(body.num_vertices() > 10_000, "{}", body.num_vertices());
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(
        &bytes[16..24],
        [720u32.to_be_bytes(), 360u32.to_be_bytes()].concat()
    );
    let o = osteon(&["example", "elbow", d.join("elbow.glb").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn skin_by_centres_of_rotation_keeps_the_twisted_cylinder_whole() {
    let d = scratch("skin-cor");
    let glb = d.join("twist.glb");
    assert!(osteon(&["example", "twist", glb.to_str().unwrap()])
        .status
        .success());
    let volume = |method: &str, clip: &str| {
        let out = d.join(format!("{method}-{clip}.obj"));
        let o = osteon(&[
            "skin",
            glb.to_str().unwrap(),
            "--clip",
            clip,
            "--time",
            "1",
            "--method",
            method,
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o).1);
        osteon::io::obj::read_obj(&out).unwrap().volume()
    };
    let rest = volume("lbs", "none");
    // Twisted 180 degrees: LBS pinches the middle to a point, CoR keeps the volume.
    let (lbs, cor) = (volume("lbs", "twist"), volume("cor", "twist"));
    assert!(lbs < 0.95 * rest, "{lbs} of {rest}");
    assert!((cor / rest - 1.0).abs() < 0.01, "{cor} of {rest}");
    // Bent 90 degrees: within half a percent.
    let bent = volume("cor", "bend");
    assert!((bent / rest - 1.0).abs() < 0.005, "{bent} of {rest}");
    // Delta mush takes --method too: at rest it gives the rest mesh back.
    let mush = volume("delta-mush", "none");
    assert!((mush / rest - 1.0).abs() < 1e-4, "{mush} of {rest}");
    let direct = volume("direct-delta-mush", "none");
    assert!((direct / rest - 1.0).abs() < 1e-4, "{direct} of {rest}");
}

#[test]
fn twist_example_has_its_two_clips_and_is_gltf_only() {
    let d = scratch("twist");
    let glb = d.join("twist.glb");
    let o = osteon(&["example", "twist", glb.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o).1);
    let (out, _) = text(&osteon(&["info", glb.to_str().unwrap()]));
    assert!(out.contains("twist") && out.contains("bend"), "{out}");
    // The picture, drawn without a browser: a PNG of 640x220 pixels.
    let png = d.join("twist.png");
    let o = osteon(&[
        "example",
        "twist",
        glb.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(&bytes[16..24], &[0, 0, 2, 128, 0, 0, 0, 220]);
    let o = osteon(&["example", "twist", d.join("twist.bvh").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("glTF"));
}

#[test]
fn view_reports_bad_arguments_and_unreadable_files_before_serving() {
    let d = scratch("view");
    let missing = d.join("nothing.bvh");
    // A screenshot of files that all fail: the errors, exit 1, no picture.
    let png = d.join("x.png");
    let o = osteon(&[
        "view",
        missing.to_str().unwrap(),
        "--screenshot",
        png.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("nothing.bvh"), "{}", text(&o).1);
    assert!(!png.exists());
    let o = osteon(&[
        "view",
        &data("lecture_arm.bvh"),
        "--screenshot",
        png.to_str().unwrap(),
        "--size",
        "wide",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("WIDTHxHEIGHT"), "{}", text(&o).1);
    assert_eq!(osteon(&["view"]).status.code(), Some(2));
    assert_eq!(
        osteon(&["view", "a.bvh", "--time", "1"]).status.code(),
        Some(2)
    );
    assert_eq!(
        osteon(&["view", "a.bvh", "--fps", "0"]).status.code(),
        Some(2)
    );
    // A point cache without its mesh (none given, no x.obj beside it), or with a mesh
    // of another vertex count: said, nothing drawn.
    let pc2 = d.join("points.pc2");
    let cache = osteon::io::pc2::PointCache {
        start: 0.0,
        rate: 1.0,
        points: 2,
        positions: {
            use osteon::glam::Vec3;
            vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z]
        },
    };
    osteon::io::pc2::write_pc2(&pc2, &cache).unwrap();
    let shoot = |extra: &[&str]| {
        let mut a = vec!["view", pc2.to_str().unwrap()];
        a.extend_from_slice(extra);
        a.extend_from_slice(&["--screenshot", png.to_str().unwrap()]);
        osteon(&a)
    };
    let o = shoot(&[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("--rest"), "{}", text(&o).1);
    let tri = d.join("tri.obj");
    std::fs::write(&tri, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let o = shoot(&["--rest", tri.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).1.contains("2 points a frame, where the rest mesh"),
        "{}",
        text(&o).1
    );
    assert!(!png.exists());
}

#[cfg(unix)]
#[test]
fn a_chromium_that_dies_is_an_error_and_leaves_no_picture() {
    use std::os::unix::fs::PermissionsExt;
    let d = scratch("deadchrome");
    let fake = d.join("chromium");
    std::fs::write(&fake, "#!/bin/sh\nexit 3\n").unwrap();
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let png = d.join("x.png");
    let o = Command::new(env!("CARGO_BIN_EXE_osteon"))
        .args(["view", &data("lecture_arm.bvh"), "--screenshot"])
        .arg(&png)
        .env("OSTEON_CHROMIUM", &fake)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("before rendering"), "{}", text(&o).1);
    assert!(!png.exists());
}

#[cfg(unix)]
#[test]
fn ctrl_c_during_a_screenshot_stops_chromium_and_osteon() {
    use std::os::unix::fs::PermissionsExt;
    let d = scratch("ctrlc");
    let fake = d.join("chromium");
    // A browser that never renders; it writes its pid so that the test can check it.
    let pidfile = d.join("pid");
    std::fs::write(
        &fake,
        format!(
            "#!/bin/sh\necho $$ > {}\nexec sleep 60\n",
            pidfile.display()
        ),
    )
    .unwrap();
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let png = d.join("x.png");
    let mut child = Command::new(env!("CARGO_BIN_EXE_osteon"))
        .args(["view", &data("lecture_arm.bvh"), "--screenshot"])
        .arg(&png)
        .env("OSTEON_CHROMIUM", &fake)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t = std::time::Instant::now();
    while !pidfile.exists() && t.elapsed().as_secs() < 20 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(200));
    let browser = std::fs::read_to_string(&pidfile)
        .unwrap()
        .trim()
        .to_string();
    Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    let status = child.wait().unwrap();
    assert!(t.elapsed().as_secs() < 20);
    assert_eq!(status.code(), Some(1));
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert!(err.contains("interrupted"), "{err}");
    assert!(!png.exists());
    // The browser is gone.
    let alive = Command::new("kill")
        .args(["-0", &browser])
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(!alive.success(), "the browser {browser} still runs");
}

#[test]
fn commands_say_which_files_they_take_and_usage_errors_exit_2() {
    let d = scratch("usage");
    let out = |n: &str| d.join(n).to_string_lossy().into_owned();
    // skin takes a skinned glTF; a BVH gets that said, not a JSON error.
    let o = osteon(&["skin", &data("lecture_arm.bvh"), "-o", &out("x.obj")]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o).1;
    assert!(
        err.contains("skinned glTF") && !err.contains("JSON"),
        "{err}"
    );
    // Outputs in a format the command does not write are refused, nothing written.
    let o = osteon(&["body", &data("lecture_arm.bvh"), "-o", &out("x.glb")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("OBJ"), "{}", text(&o).1);
    assert!(!d.join("x.glb").exists());
    let body = out("arm.obj");
    let o = osteon(&[
        "body",
        &data("lecture_arm.bvh"),
        "--resolution",
        "32",
        "-o",
        &body,
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    // rig with a mesh and no skeleton.
    let o = osteon(&["rig", &body, "-o", &out("x.glb")]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o).1);
    // fk --clip is for glTF.
    let o = osteon(&["fk", &data("lecture_arm.bvh"), "--clip", "a"]);
    assert_eq!(o.status.code(), Some(2));
    // info and validate of an OBJ.
    let o = osteon(&["info", &body]);
    assert!(o.status.success(), "{}", text(&o).1);
    assert!(
        text(&o).0.contains("vertices") && text(&o).0.contains("closed"),
        "{}",
        text(&o).0
    );
    std::fs::write(d.join("bad.obj"), "v 0 0 0\nv 1 0 0\nf 1 2 7\n").unwrap();
    let o = osteon(&["validate", &body, &out("bad.obj")]);
    assert_eq!(o.status.code(), Some(1));
    let (so, se) = text(&o);
    assert!(
        so.contains("arm.obj: ok") && so.contains("2 file(s), 1 invalid"),
        "{so}"
    );
    assert!(se.contains("bad.obj:3"), "{se}");
}

#[test]
fn gltf_files_validate_and_give_joint_positions() {
    let d = scratch("gltf-fk");
    let glb = d.join("arm.glb");
    let glb = glb.to_str().unwrap();
    assert!(osteon(&["convert", &data("lecture_arm.bvh"), glb])
        .status
        .success());
    let o = osteon(&["validate", glb]);
    assert!(o.status.success(), "{}", text(&o).1);
    assert!(text(&o).0.contains("arm.glb: ok"));
    // A glTF cut short is invalid, said on stderr.
    let bytes = std::fs::read(glb).unwrap();
    std::fs::write(d.join("cut.glb"), &bytes[..bytes.len() / 2]).unwrap();
    let o = osteon(&["validate", d.join("cut.glb").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("cut.glb"), "{}", text(&o).1);
    // fk of the glTF clip gives the BVH's positions at the same time.
    for t in ["0", "0.25", "0.6"] {
        let (names, a) = fk_json(&[
            "fk",
            &data("lecture_arm.bvh"),
            "--time",
            t,
            "--format",
            "json",
        ]);
        let (gnames, b) = fk_json(&["fk", glb, "--clip", "0", "--time", t, "--format", "json"]);
        assert_eq!(names, gnames);
        for (p, q) in a.iter().zip(&b) {
            for c in 0..3 {
                assert!((p[c] - q[c]).abs() < 1e-3, "t = {t}: {p:?} {q:?}");
            }
        }
    }
    let o = osteon(&["fk", glb, "--time", "99"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("outside the clip"), "{}", text(&o).1);
}

#[test]
fn lenient_reads_a_file_cut_in_a_frame_line() {
    let d = scratch("cut");
    let text_in = std::fs::read_to_string(data("lecture_arm.bvh")).unwrap();
    let cut = &text_in[..text_in.trim_end().len() - 2];
    let path = d.join("cut.bvh");
    std::fs::write(&path, cut).unwrap();
    let p = path.to_str().unwrap();
    assert_eq!(osteon(&["info", p]).status.code(), Some(1));
    let o = osteon(&["info", p, "--lenient"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.contains("cut short"), "{out}");
}

#[test]
fn info_reports_the_influences_a_file_uses() {
    let d = scratch("influences");
    let glb = d.join("arm2.glb");
    let o = osteon(&[
        "rig",
        "--body",
        &data("lecture_arm.bvh"),
        "--method",
        "distance",
        "--influences",
        "2",
        "-o",
        glb.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let (out, _) = text(&osteon(&["info", glb.to_str().unwrap()]));
    assert!(out.contains(" 2 influences"), "{out}");
    // The same joint count in example and info.
    let w = d.join("w.bvh");
    let e = text(&osteon(&["example", "walker", w.to_str().unwrap()])).1;
    let i = text(&osteon(&["info", w.to_str().unwrap()])).0;
    assert!(e.contains("joints: 21 (+ 5 end sites)"), "{e}");
    assert!(i.contains("joints: 21 (+ 5 end sites)"), "{i}");
}

#[test]
fn conversions_keep_what_they_are_given() {
    let (Some(fox), Some(robot)) = (shared("mesh/Fox.glb"), shared("mesh/RobotExpressive.glb"))
    else {
        return;
    };
    let d = scratch("keep");
    let out = |n: &str| d.join(n).to_string_lossy().into_owned();
    // glTF to glTF: every mesh, skin, clip and material.
    let o = osteon(&["convert", &robot, &out("robot.glb"), "--fps", "30"]);
    assert!(o.status.success(), "{}", text(&o).1);
    let a = osteon::io::gltf::read_gltf(&robot).unwrap();
    let b = osteon::io::gltf::read_gltf(out("robot.glb")).unwrap();
    assert_eq!(a.meshes.len(), b.meshes.len());
    assert_eq!(a.skins.len(), b.skins.len());
    assert_eq!(b.skins[0].animations.len(), 14);
    assert!(b.skins[0]
        .animations
        .iter()
        .all(|c| (c.clip.fps() - 30.0).abs() < 1e-9));
    assert_eq!(a.materials.materials, b.materials.materials);
    // The face's morph weight animations go along, resampled with the clips.
    assert_eq!(a.morph_animations.len(), 14);
    assert_eq!(b.morph_animations.len(), a.morph_animations.len());
    for m in &b.morph_animations {
        let t = &m.tracks[0].times;
        assert!((t[1] - t[0] - 1.0 / 30.0).abs() < 1e-6, "{}", m.name);
    }
    // rig keeps the mesh's name, materials, textures and images.
    let o = osteon(&[
        "rig",
        &fox,
        &fox,
        "--method",
        "distance",
        "-o",
        &out("fox.glb"),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let f = osteon::io::gltf::read_gltf(&fox).unwrap();
    let r = osteon::io::gltf::read_gltf(out("fox.glb")).unwrap();
    assert_eq!(r.meshes[0].name, "fox1");
    assert_eq!(r.meshes[0].primitives[0].material, Some(0));
    assert_eq!(r.materials.materials, f.materials.materials);
    assert_eq!(r.materials.images[0].bytes, f.materials.images[0].bytes);
    assert_eq!(r.skins[0].animations.len(), 3);
    // convert --mesh checks sizes as rig does: a mesh 100 times the skeleton is refused.
    let body = out("arm.obj");
    assert!(osteon(&[
        "body",
        &data("lecture_arm.bvh"),
        "--resolution",
        "32",
        "-o",
        &body
    ])
    .status
    .success());
    let o = osteon(&[
        "convert",
        &data("lecture_arm.bvh"),
        &out("small.glb"),
        "--mesh",
        &body,
        "--scale",
        "0.01",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).1.contains("times the mesh's size"),
        "{}",
        text(&o).1
    );
    assert!(!d.join("small.glb").exists());
    let o = osteon(&[
        "convert",
        &data("lecture_arm.bvh"),
        &out("arm.glb"),
        "--mesh",
        &body,
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
}

/// Model position and rotation of `joint` at frame `f` of a BVH file, by the core's
/// forward kinematics.
fn joint_at(path: &str, joint: &str, f: usize) -> (osteon::glam::Vec3, osteon::glam::Quat) {
    let clip = osteon::io::bvh::read_bvh(path).unwrap().clip;
    let sk = clip.skeleton();
    let pose = osteon::Pose {
        rotations: clip.frame(f).rotations.to_vec(),
        translations: clip.frame(f).translations.to_vec(),
        scales: Vec::new(),
    };
    let mut m = vec![osteon::glam::Mat4::IDENTITY; sk.len()];
    osteon::forward_kinematics(sk, pose.as_ref(), &mut m).unwrap();
    let (_, q, t) = m[sk.find(joint).unwrap()].to_scale_rotation_translation();
    (t, q)
}

/// Both hands together (FABRIK on the tree), a hand's orientation, and the body
/// pulled by its hands beyond their reach with --translate-root.
#[test]
fn ik_solves_several_targets_together_with_orientations_and_a_moving_root() {
    use osteon::glam::{Quat, Vec3};
    let Some(cmu) = shared("bvh/cmu_01_03.bvh") else {
        return;
    };
    let d = scratch("ik-together");
    let out = d.join("ik.bvh");
    let outs = out.to_str().unwrap();
    let (lh, lq) = joint_at(&cmu, "LeftHand", 0);
    let (rh, _) = joint_at(&cmu, "RightHand", 0);
    let (hips, _) = joint_at(&cmu, "Hips", 0);
    let arg = |name: &str, p: Vec3| format!("{name}={},{},{}", p.x, p.y, p.z);
    // Hands 4 units up and towards each other, the left hand turned 40 degrees.
    let (l, r) = (
        lh + Vec3::new(-2.0, 4.0, 0.0),
        rh + Vec3::new(2.0, 4.0, 0.0),
    );
    let turned = (Quat::from_rotation_y(0.7) * lq).normalize();
    for method in ["fabrik", "dls"] {
        let orient = format!(
            "LeftHand={},{},{},{}",
            turned.x, turned.y, turned.z, turned.w
        );
        let o = osteon(&[
            "ik",
            &cmu,
            "--target",
            &arg("LeftHand", l),
            "--target",
            &arg("RightHand", r),
            "--orientation",
            &orient,
            "--method",
            method,
            "-o",
            outs,
        ]);
        assert!(o.status.success(), "{method}: {}", text(&o).1);
        let (pl, ql) = joint_at(outs, "LeftHand", 0);
        let (pr, _) = joint_at(outs, "RightHand", 0);
        assert!(
            pl.distance(l) < 0.02 && pr.distance(r) < 0.02,
            "{method}: {pl} {pr}"
        );
        assert!(
            ql.angle_between(turned) < 1e-3,
            "{method}: {}",
            ql.angle_between(turned)
        );
        assert!(
            joint_at(outs, "Hips", 0).0.distance(hips) < 1e-4,
            "{method}: the hips moved"
        );
    }
    // Pulled 25 units along x: out of reach unless the root moves.
    let pull = Vec3::new(25.0, 0.0, 0.0);
    let targets = [arg("LeftHand", lh + pull), arg("RightHand", rh + pull)];
    let base = [
        "ik",
        &cmu,
        "--target",
        &targets[0],
        "--target",
        &targets[1],
        "-o",
        outs,
    ];
    let o = osteon(&base);
    assert!(o.status.success());
    assert!(joint_at(outs, "LeftHand", 0).0.distance(lh + pull) > 1.0);
    let o = osteon(&[&base[..], &["--translate-root"]].concat());
    assert!(o.status.success(), "{}", text(&o).1);
    assert!(joint_at(outs, "LeftHand", 0).0.distance(lh + pull) < 0.02);
    assert!(joint_at(outs, "RightHand", 0).0.distance(rh + pull) < 0.02);
    assert!(
        joint_at(outs, "Hips", 0).0.x > hips.x + 5.0,
        "the hips stayed"
    );
    // An orientation needs a target on its joint, and a unit quaternion.
    for bad in ["Head=0,0,0,1", "LeftHand=0,0,0,2", "LeftHand=0,0,1"] {
        let o = osteon(&[&base[..], &["--orientation", bad]].concat());
        assert_eq!(o.status.code(), Some(2), "{bad}");
    }
}

#[test]
fn ik_puts_a_joint_on_its_target_and_keeps_the_other_frames() {
    let Some(cmu) = shared("bvh/cmu_01_03.bvh") else {
        return;
    };
    let d = scratch("ik");
    let out = d.join("ik.bvh");
    let (names, before) = fk_json(&["fk", &cmu, "--frame", "0", "--format", "json"]);
    let hand = names.iter().position(|n| n == "LeftHand").unwrap();
    let want = [
        before[hand][0] - 3.0,
        before[hand][1] + 2.0,
        before[hand][2] + 1.0,
    ];
    let target = format!("LeftHand={},{},{}", want[0], want[1], want[2]);
    for method in ["fabrik", "ccd", "dls"] {
        let o = osteon(&[
            "ik",
            &cmu,
            "--frame",
            "0",
            "--target",
            &target,
            "--method",
            method,
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o).1);
        let (_, after) = fk_json(&[
            "fk",
            out.to_str().unwrap(),
            "--frame",
            "0",
            "--format",
            "json",
        ]);
        let e = (0..3)
            .map(|c| (after[hand][c] - want[c]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(e < 0.01, "{method}: the hand is {e} from its target");
        // Other frames as they were.
        let a = fk_json(&["fk", &cmu, "--frame", "7", "--format", "json"]).1;
        let b = fk_json(&[
            "fk",
            out.to_str().unwrap(),
            "--frame",
            "7",
            "--format",
            "json",
        ])
        .1;
        for (p, q) in a.iter().zip(&b) {
            for c in 0..3 {
                assert!((p[c] - q[c]).abs() < 1e-3, "{method}: frame 7 moved");
            }
        }
    }
    // Two-bone on an explicit chain, and usage errors.
    let o = osteon(&[
        "ik",
        &cmu,
        "--target",
        &target,
        "--method",
        "two-bone",
        "--root",
        "LeftHand=LeftArm",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    assert_eq!(
        osteon(&[
            "ik",
            &cmu,
            "--target",
            "Tail=1,2,3",
            "-o",
            out.to_str().unwrap()
        ])
        .status
        .code(),
        Some(2)
    );
    assert_eq!(
        osteon(&[
            "ik",
            &cmu,
            "--target",
            "LeftHand=1,2",
            "-o",
            out.to_str().unwrap()
        ])
        .status
        .code(),
        Some(2)
    );
    assert_eq!(
        osteon(&[
            "ik",
            &cmu,
            "--target",
            &target,
            "-o",
            d.join("x.glb").to_str().unwrap()
        ])
        .status
        .code(),
        Some(2)
    );
}

#[test]
fn footlock_reports_the_sliding_it_removes() {
    let Some(walk) = shared("bvh/games105_walk_forward.bvh") else {
        return;
    };
    let d = scratch("footlock");
    let out = d.join("locked.bvh");
    let o = osteon(&["footlock", &walk, "-o", out.to_str().unwrap()]);
    let err = text(&o).1;
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("feet lAnkle, rAnkle") && err.contains("sliding"),
        "{err}"
    );
    let a = osteon::io::bvh::read_bvh(&walk).unwrap().clip;
    let b = osteon::io::bvh::read_bvh(&out).unwrap().clip;
    assert_eq!(a.num_frames(), b.num_frames());
    let o = osteon(&[
        "footlock",
        &walk,
        "--joints",
        "lAnkle,nose",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

/// `osteon graph` on the games105 clips (listed in two joint orders), `osteon synth`
/// from it: a BVH of the asked length, a report whose stretches are frames of the
/// sources and whose transitions start where the graph allows; clear errors.
#[test]
fn graph_and_synth_make_new_motion_from_captured_clips() {
    let names = ["walk_forward", "walk_and_turn_left", "run_forward", "idle"];
    let Some(files) = names
        .iter()
        .map(|n| shared(&format!("bvh/games105_{n}.bvh")))
        .collect::<Option<Vec<_>>>()
    else {
        return;
    };
    let d = scratch("graph");
    let (g, out, rep) = (d.join("g.json"), d.join("s.bvh"), d.join("r.json"));
    let mut args = vec!["graph"];
    args.extend(files.iter().map(|s| s.as_str()));
    let png = d.join("m.png");
    args.extend(["-o", g.to_str().unwrap(), "--matrix", png.to_str().unwrap()]);
    let o = osteon(&args);
    assert!(o.status.success(), "{}", text(&o).1);
    assert!(text(&o).1.contains("strongly connected"), "{}", text(&o).1);
    // The matrix picture: a PNG as many pixels a side as frames (under 1024).
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let side = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    assert_eq!(side, u32::from_be_bytes(bytes[20..24].try_into().unwrap()));
    let graph: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&g).unwrap()).unwrap();
    assert!(!graph["transitions"].as_array().unwrap().is_empty());
    let o = osteon(&[
        "synth",
        g.to_str().unwrap(),
        "--seconds",
        "12",
        "--seed",
        "5",
        "-o",
        out.to_str().unwrap(),
        "--report",
        rep.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let clip = osteon::io::bvh::read_bvh(&out).unwrap().clip;
    assert_eq!(clip.num_frames(), 360);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
    let frames: Vec<u64> = graph["sources"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["frames"].as_u64().unwrap())
        .collect();
    assert_eq!(side as u64, frames.iter().sum::<u64>());
    for s in report["segments"].as_array().unwrap() {
        let (src, a, b) = (
            s["source"].as_u64().unwrap(),
            s["start"].as_u64().unwrap(),
            s["end"].as_u64().unwrap(),
        );
        assert!(a <= b && b < frames[src as usize], "{s}");
    }
    let allowed: Vec<(&serde_json::Value, &serde_json::Value)> = graph["transitions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| (&t["from"], &t["to"]))
        .collect();
    let used = report["transitions"].as_array().unwrap();
    assert!(!used.is_empty());
    for t in used {
        assert!(
            allowed.contains(&(&t["from"], &t["to"])),
            "{t} is not a transition of the graph"
        );
    }
    // The same seed, the same motion.
    let again = d.join("s2.bvh");
    assert!(osteon(&[
        "synth",
        g.to_str().unwrap(),
        "--seconds",
        "12",
        "--seed",
        "5",
        "-o",
        again.to_str().unwrap()
    ])
    .status
    .success());
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&again).unwrap());
    // A path to follow: a quarter circle to the left, 4 m radius, as CSV.
    let csv = d.join("path.csv");
    let mut t = String::from("x,z\n");
    for i in 0..=12 {
        let a = i as f32 / 12.0 * std::f32::consts::FRAC_PI_2;
        t += &format!("{},{}\n", 4.0 * (1.0 - a.cos()), 4.0 * a.sin());
    }
    std::fs::write(&csv, t).unwrap();
    let walked = d.join("p.bvh");
    let o = osteon(&[
        "synth",
        g.to_str().unwrap(),
        "--path",
        csv.to_str().unwrap(),
        "-o",
        walked.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let clip = osteon::io::bvh::read_bvh(&walked).unwrap().clip;
    let last = clip.frame(clip.num_frames() - 1).translations[0];
    let first = clip.frame(0).translations[0];
    assert!(first.x.hypot(first.z) < 0.3, "starts at {first}");
    assert!((last.x - 4.0).hypot(last.z - 4.0) < 0.5, "ends at {last}");
    // A bad path: the file, line and column of what is wrong.
    std::fs::write(&csv, "x,z\n0,0\n1,zz\n").unwrap();
    let o = osteon(&[
        "synth",
        g.to_str().unwrap(),
        "--path",
        csv.to_str().unwrap(),
        "-o",
        walked.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        text(&o).1.contains("path.csv:3:3: expected a number"),
        "{}",
        text(&o).1
    );
    // Errors: another skeleton, a wrong output, a file that is not a graph.
    let Some(cmu) = shared("bvh/cmu_01_03.bvh") else {
        return;
    };
    let o = osteon(&["graph", &files[0], &cmu, "-o", g.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("not the skeleton of"), "{}", text(&o).1);
    assert_eq!(
        osteon(&["graph", &files[0], "-o", d.join("g.bvh").to_str().unwrap()])
            .status
            .code(),
        Some(2)
    );
    assert_eq!(
        osteon(&[
            "synth",
            rep.to_str().unwrap(),
            "--seconds",
            "1",
            "-o",
            out.to_str().unwrap()
        ])
        .status
        .code(),
        Some(2)
    );
}

#[test]
fn dataset_builds_a_store_lists_failures_and_resumes() {
    let d = scratch("dataset");
    let corpus = d.join("corpus");
    std::fs::create_dir_all(corpus.join("nested")).unwrap();
    let walker = corpus.join("walker.bvh");
    let robot = corpus.join("nested/robot.bvh");
    assert!(osteon(&["example", "walker", walker.to_str().unwrap()])
        .status
        .success());
    assert!(osteon(&["example", "robot", robot.to_str().unwrap()])
        .status
        .success());
    std::fs::write(
        corpus.join("broken.bvh"),
        "HIERARCHY\nROOT a\n{\n  OFFSET 1 2\n}\n",
    )
    .unwrap();
    let out = d.join("out.zarr");
    let args = |extra: &[&str]| {
        let mut a = vec![
            "dataset",
            corpus.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ];
        a.extend_from_slice(extra);
        osteon(&a)
    };
    let o = args(&["--fps", "30", "--window", "16", "--stride", "8"]);
    let (stdout, stderr) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{stdout}{stderr}");
    assert!(
        stdout.contains("3 file(s)")
            && stdout.contains("2 clip(s)")
            && stdout.contains("in 2 group(s); 1 failed"),
        "{stdout}"
    );
    // The failure with its file, line and column.
    assert!(stderr.contains("broken.bvh:5:1:"), "{stderr}");
    for f in [".zgroup", "manifest.parquet"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // Again: both clips known, nothing added, the failure tried and listed again.
    let o = args(&["--fps", "30", "--window", "16", "--stride", "8"]);
    let (stdout, stderr) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{stdout}{stderr}");
    assert!(
        stdout.contains("0 clip(s)") && stdout.contains("2 already stored"),
        "{stdout}"
    );
    // Other options on the same store: refused (exit 1), the store kept.
    let o = args(&["--fps", "60"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("other options"), "{}", text(&o).1);
    // Usage errors: exit 2.
    for bad in [
        &["--features", "rot7d"][..],
        &["--units", "furlong"],
        &["--fps", "-3"],
    ] {
        assert_eq!(args(bad).status.code(), Some(2), "{bad:?}");
    }
    let missing = osteon(&[
        "dataset",
        d.join("nothing_here").to_str().unwrap(),
        "-o",
        d.join("x.zarr").to_str().unwrap(),
    ]);
    assert_eq!(missing.status.code(), Some(2));
    // Nothing readable: exit 1, the manifest still lists the failure.
    let only_broken = d.join("broken_only.zarr");
    let o = osteon(&[
        "dataset",
        corpus.join("broken.bvh").to_str().unwrap(),
        "-o",
        only_broken.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(1), "{:?}", text(&o));
    assert!(only_broken.join("manifest.parquet").is_file());
}

#[test]
fn convert_many_files_into_a_folder() {
    let d = scratch("convert-many");
    let src = d.join("src");
    std::fs::create_dir_all(src.join("a")).unwrap();
    std::fs::create_dir_all(src.join("b")).unwrap();
    for (name, at) in [
        ("walker", "a/walk.bvh"),
        ("robot", "b/walk.bvh"),
        ("robot", "robot.bvh"),
    ] {
        assert!(osteon(&["example", name, src.join(at).to_str().unwrap()])
            .status
            .success());
    }
    std::fs::write(src.join("broken.bvh"), "HIERARCHY\nROOT a\n{\n").unwrap();
    let out = d.join("out");
    let o = osteon(&[
        "convert",
        src.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
        "--to",
        "glb",
        "--fps",
        "24",
    ]);
    let (stdout, stderr) = text(&o);
    // One failure: exit 1, the others written, two inputs named walk made unique.
    assert_eq!(o.status.code(), Some(1), "{stdout}{stderr}");
    assert!(stdout.contains("3 of 4 file(s) converted"), "{stdout}");
    assert!(stderr.contains("broken.bvh"), "{stderr}");
    for f in ["walk.glb", "walk_2.glb", "robot.glb"] {
        let info = osteon(&["info", out.join(f).to_str().unwrap()]);
        assert!(info.status.success(), "{f}");
        assert!(
            text(&info).0.contains("24.000 fps"),
            "{f}: {}",
            text(&info).0
        );
    }
    assert!(!out.join("broken.glb").exists());
    // Usage errors: another format, IN OUT with a third path.
    assert_eq!(
        osteon(&[
            "convert",
            src.to_str().unwrap(),
            "--out-dir",
            out.to_str().unwrap(),
            "--to",
            "fbx"
        ])
        .status
        .code(),
        Some(2)
    );
    let w = src.join("robot.bvh");
    let w = w.to_str().unwrap();
    assert_eq!(osteon(&["convert", w, w, w]).status.code(), Some(2));
}

#[test]
fn skin_with_a_lattice() {
    let d = scratch("skin-ffd");
    let glb = d.join("twist.glb");
    assert!(osteon(&["example", "twist", glb.to_str().unwrap()])
        .status
        .success());
    let obj = |extra: &[&str], name: &str| {
        let out = d.join(name);
        let mut a = vec![
            "skin",
            glb.to_str().unwrap(),
            "--clip",
            "bend",
            "--time",
            "1.0",
            "-o",
            out.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        let o = osteon(&a);
        assert!(o.status.success(), "{:?}", text(&o));
        let v: Vec<[f32; 3]> = std::fs::read_to_string(&out)
            .unwrap()
            .lines()
            .filter(|l| l.starts_with("v "))
            .map(|l| {
                let p: Vec<f32> = l
                    .split_whitespace()
                    .skip(1)
                    .map(|x| x.parse().unwrap())
                    .collect();
                [p[0], p[1], p[2]]
            })
            .collect();
        v
    };
    let (plain, lattice) = (obj(&[], "lbs.obj"), obj(&["--ffd", "2x6x2"], "ffd.obj"));
    assert_eq!(plain.len(), lattice.len());
    // The bend is followed: the caps go where skinning puts them (the lattice's
    // corners lie beyond the mesh), the middle moves less sharply.
    let far = |v: &[[f32; 3]]| v.iter().map(|p| p[0]).fold(f32::INFINITY, f32::min);
    assert!(
        (far(&plain) - far(&lattice)).abs() < 0.1,
        "{} vs {}",
        far(&plain),
        far(&lattice)
    );
    // The example: the bent cylinder through its lattice, and the picture.
    let (lat, png) = (d.join("lattice.obj"), d.join("lattice.png"));
    let o = osteon(&[
        "example",
        "lattice",
        lat.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{:?}", text(&o));
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    assert!(
        std::fs::read_to_string(&lat)
            .unwrap()
            .lines()
            .filter(|l| l.starts_with("v "))
            .count()
            > 1000
    );
    assert_eq!(
        osteon(&["example", "lattice", d.join("l.glb").to_str().unwrap()])
            .status
            .code(),
        Some(2)
    );
    let x = d.join("x.obj");
    for bad in [
        &["--ffd", "2x6"][..],
        &["--ffd", "0x1x1"],
        &["--ffd", "2x2x2", "--method", "dqs"],
    ] {
        let mut a = vec!["skin", glb.to_str().unwrap(), "-o", x.to_str().unwrap()];
        a.extend_from_slice(bad);
        assert_eq!(osteon(&a).status.code(), Some(2), "{bad:?}");
    }
}

#[test]
fn skin_writes_every_mesh_of_the_scene() {
    let (Some(robot), Some(morph)) = (
        shared("mesh/RobotExpressive.glb"),
        shared("mesh/SimpleMorph.gltf"),
    ) else {
        return;
    };
    let d = scratch("skin-scene");
    let count = |p: &std::path::Path| {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .filter(|l| l.starts_with("v "))
            .count()
    };
    let g = osteon::io::gltf::read_gltf(&robot).unwrap();
    let all: usize = g.meshes.iter().map(|m| m.mesh.num_vertices()).sum();
    for args in [
        &["--clip", "Wave", "--time", "1.0"][..],
        &["--clip", "none"],
    ] {
        let out = d.join("robot.obj");
        let mut a = vec!["skin", robot.as_str(), "-o", out.to_str().unwrap()];
        a.extend_from_slice(args);
        let o = osteon(&a);
        assert!(o.status.success(), "{:?}", text(&o));
        assert_eq!(
            count(&out),
            all,
            "{args:?}: every mesh, the head and hands included"
        );
    }
    // A mesh with morph targets and no skin: written, morphed at the time.
    let out = d.join("morph.obj");
    let o = osteon(&[
        "skin",
        morph.as_str(),
        "--time",
        "0.5",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{:?}", text(&o));
    assert_eq!(count(&out), 3);
    // --frames needs a skin's clip to step through.
    let o = osteon(&[
        "skin",
        morph.as_str(),
        "--frames",
        "-o",
        d.join("f").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{:?}", text(&o));
}

#[test]
fn bake_a_clip_as_a_point_cache_or_obj_files() {
    let Some(fox) = shared("mesh/Fox.glb") else {
        return;
    };
    let d = scratch("bake");
    let pc2 = d.join("walk.pc2");
    let o = osteon(&["bake", &fox, "--clip", "Walk", "-o", pc2.to_str().unwrap()]);
    assert!(o.status.success(), "{:?}", text(&o));
    let c = osteon::io::pc2::read_pc2(&pc2).unwrap();
    // 0.708 s at the clip's 24 fps: 18 samples of the fox's 1728 vertices.
    assert_eq!(
        (c.samples(), c.points, c.start, c.rate),
        (18, 1728, 0.0, 1.0)
    );
    // Sample k is the scene at k / 24 s, as skin writes it.
    let obj = d.join("at.obj");
    let t = format!("{}", 7.0 / 24.0);
    assert!(osteon(&[
        "skin",
        &fox,
        "--clip",
        "Walk",
        "--time",
        &t,
        "-o",
        obj.to_str().unwrap()
    ])
    .status
    .success());
    let m = osteon::io::obj::read_obj(&obj).unwrap();
    for (a, b) in m.positions.iter().zip(c.sample(7)) {
        assert!((*a - *b).length() < 1e-3, "{a} vs {b}");
    }
    // OBJ files at another rate.
    let dir = d.join("frames");
    assert!(osteon(&[
        "bake",
        &fox,
        "--clip",
        "Walk",
        "--fps",
        "10",
        "-o",
        dir.to_str().unwrap()
    ])
    .status
    .success());
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 8);
    // The OBJ files read back as a sequence: the PC2 of the same rate, point for point.
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let (mesh, seq) = osteon::io::pc2::read_obj_sequence(&files).unwrap();
    assert_eq!((mesh.num_vertices(), seq.samples()), (1728, 8));
    let pc10 = d.join("walk10.pc2");
    assert!(osteon(&[
        "bake",
        &fox,
        "--clip",
        "Walk",
        "--fps",
        "10",
        "-o",
        pc10.to_str().unwrap()
    ])
    .status
    .success());
    assert_eq!(
        osteon::io::pc2::read_pc2(&pc10).unwrap().positions,
        seq.positions
    );
    let info = osteon(&["info", pc10.to_str().unwrap()]);
    assert!(
        text(&info).0.contains("8 samples of 1728 points"),
        "{:?}",
        text(&info)
    );
    // Another mesh in the sequence: refused, naming it.
    let robot = d.join("robot.obj");
    assert!(osteon(&[
        "skin",
        &fox,
        "--clip",
        "none",
        "-o",
        robot.to_str().unwrap()
    ])
    .status
    .success());
    std::fs::write(
        &robot,
        std::fs::read_to_string(&robot)
            .unwrap()
            .replacen("f ", "# f ", 1),
    )
    .unwrap();
    files.push(robot);
    let err = osteon::io::pc2::read_obj_sequence(&files)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("not the same mesh") && err.contains("robot.obj"),
        "{err}"
    );
    for bad in [
        &["-o", "x.obj"][..],
        &["--fps", "0", "-o", "x.pc2"],
        &["--clip", "none", "-o", "x.pc2"],
    ] {
        let mut a = vec!["bake", fox.as_str()];
        a.extend_from_slice(bad);
        assert_eq!(osteon(&a).status.code(), Some(2), "{bad:?}");
    }
}

#[test]
fn fit_rig_gives_a_baked_character_back_as_a_skinned_gltf() {
    let Some(fox) = shared("mesh/Fox.glb") else {
        return;
    };
    let d = scratch("fit-rig");
    let seq = d.join("walk.glb");
    let o = osteon(&["bake", &fox, "--clip", "Walk", "-o", seq.to_str().unwrap()]);
    assert!(o.status.success(), "{:?}", text(&o));
    let out = d.join("fit.glb");
    let png = d.join("fit.png");
    let o = osteon(&[
        "fit-rig",
        seq.to_str().unwrap(),
        "--bones",
        "24",
        "--png",
        png.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "{stderr}");
    // "... rms error E (P % of the D diagonal)"
    let pct: f64 = stdout
        .split(" % of the")
        .next()
        .and_then(|s| s.rsplit('(').next())
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or_else(|| panic!("no percentage in {stdout:?}"));
    assert!(pct < 0.5, "{stdout}");
    // The picture: a PNG of 640 x 320.
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(
        &bytes[16..24],
        [640u32.to_be_bytes(), 320u32.to_be_bytes()].concat()
    );
    let g = osteon::io::gltf::read_gltf(&out).unwrap();
    assert_eq!(g.skins[0].skeleton.len(), 24);
    assert_eq!(g.skins[0].animations[0].clip.num_frames(), 18);
    // The fitted rig bakes back to the sequence it came from.
    let back = d.join("back.pc2");
    assert!(
        osteon(&["bake", out.to_str().unwrap(), "-o", back.to_str().unwrap()])
            .status
            .success()
    );
    let a = osteon::io::pc2::read_pc2(&back).unwrap();
    // Not walk.pc2: walk.glb beside it would be taken for its mesh.
    let pc2 = d.join("points.pc2");
    assert!(
        osteon(&["bake", &fox, "--clip", "Walk", "-o", pc2.to_str().unwrap()])
            .status
            .success()
    );
    let b = osteon::io::pc2::read_pc2(&pc2).unwrap();
    assert_eq!(a.samples(), b.samples());
    let rms = (a
        .positions
        .iter()
        .zip(&b.positions)
        .map(|(x, y)| (*x - *y).length_squared() as f64)
        .sum::<f64>()
        / a.positions.len() as f64)
        .sqrt();
    assert!(rms < 0.005 * 183.0, "{rms}");
    // A point cache has no triangles: --rest gives them (or x.obj beside x.pc2), or
    // the command says so.
    let o = osteon(&[
        "fit-rig",
        pc2.to_str().unwrap(),
        "--bones",
        "4",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("--rest"), "{:?}", text(&o));
    let o = osteon(&[
        "fit-rig",
        seq.to_str().unwrap(),
        "--bones",
        "4",
        "-o",
        d.join("x.obj").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn skin_raises_wrinkles_inside_the_bends() {
    let Some(fox) = shared("mesh/Fox.glb") else {
        return;
    };
    let d = scratch("wrinkles");
    let (plain, wrinkled) = (d.join("plain.obj"), d.join("wrinkled.obj"));
    let run = |extra: &[&str], out: &PathBuf| {
        let mut a = vec!["skin", fox.as_str(), "--clip", "Walk", "--time", "0.3"];
        a.extend_from_slice(extra);
        a.extend_from_slice(&["-o", out.to_str().unwrap()]);
        osteon(&a)
    };
    assert!(run(&[], &plain).status.success());
    let o = run(&["--wrinkles", "auto"], &wrinkled);
    assert!(o.status.success(), "{:?}", text(&o));
    assert!(text(&o).1.contains("wrinkle(s) placed"));
    let (a, b) = (
        osteon::io::obj::read_obj(&plain).unwrap(),
        osteon::io::obj::read_obj(&wrinkled).unwrap(),
    );
    assert_eq!(a.num_vertices(), b.num_vertices());
    let moved = a
        .positions
        .iter()
        .zip(&b.positions)
        .filter(|(x, y)| x != y)
        .count();
    // Some vertices about the knees and elbows, far from all of them.
    assert!(moved > 0 && moved < a.num_vertices() / 4, "{moved} moved");
    // A JSON file that does not parse names where.
    let bad = d.join("bad.json");
    std::fs::write(&bad, "{\"wrinkles\": [\n  {\"joint\": }]}").unwrap();
    let o = run(&["--wrinkles", bad.to_str().unwrap()], &wrinkled);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("line 2, column"), "{:?}", text(&o));
}

#[test]
fn skeleton_finds_a_humanoid_in_a_bare_body_and_rig_makes_it_walk() {
    let dir = scratch("skeleton");
    let walker = dir.join("walker.bvh");
    osteon::io::bvh::write_bvh(&walker, &osteon::builtin::walker()).unwrap();
    let body = dir.join("body.obj");
    let o = osteon(&[
        "body",
        walker.to_str().unwrap(),
        "-o",
        body.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let (skel, curve) = (dir.join("found.bvh"), dir.join("curve.obj"));
    let o = osteon(&[
        "skeleton",
        body.to_str().unwrap(),
        "-o",
        skel.to_str().unwrap(),
        "--curve",
        curve.to_str().unwrap(),
        "--png",
        dir.join("found.png").to_str().unwrap(),
    ]);
    let err = text(&o).1;
    assert!(o.status.success(), "{err}");
    assert!(err.contains("humanoid: "), "{err}");
    let png = std::fs::read(dir.join("found.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let found = osteon::io::bvh::read_bvh(&skel).unwrap().clip;
    let sk = found.skeleton();
    for name in [
        "Hips",
        "Spine",
        "Chest",
        "Neck",
        "Head",
        "LeftArm",
        "RightToeBase",
    ] {
        assert!(sk.find(name).is_some(), "{name} in {:?}", sk.names());
    }
    // The rest pose is in the offsets, in the mesh's place: every joint in its box.
    let mesh = osteon::io::obj::read_obj(&body).unwrap();
    let (lo, hi) = mesh.bounds().unwrap();
    for p in osteon::rig::rest_positions(sk) {
        assert!(
            p.cmpge(lo).all() && p.cmple(hi).all(),
            "{p} outside {lo}..{hi}"
        );
    }
    assert!(found
        .rotations()
        .iter()
        .all(|q| q.abs_diff_eq(osteon::glam::Quat::IDENTITY, 1e-6)));
    let lines = std::fs::read_to_string(&curve).unwrap();
    assert!(lines.lines().filter(|l| l.starts_with("l ")).count() > 20);
    // --plain keeps the curve's own joints.
    let o = osteon(&[
        "skeleton",
        body.to_str().unwrap(),
        "-o",
        skel.to_str().unwrap(),
        "--plain",
    ]);
    assert!(o.status.success());
    let plain = osteon::io::bvh::read_bvh(&skel).unwrap().clip;
    assert!(plain.skeleton().find("Hips").is_none());
    // Rig the bare body with a clip of another skeleton: retargeted by joint names.
    let clip = dir.join("walk.bvh");
    osteon::io::bvh::write_bvh(&clip, &osteon::builtin::walker()).unwrap();
    let glb = dir.join("walking.glb");
    let o = osteon(&[
        "rig",
        body.to_str().unwrap(),
        "--auto-skeleton",
        "--clip",
        clip.to_str().unwrap(),
        "-o",
        glb.to_str().unwrap(),
    ]);
    let err = text(&o).1;
    assert!(o.status.success(), "{err}");
    assert!(err.contains("21 of 21 joints matched"), "{err}");
    let g = osteon::io::gltf::read_gltf(&glb).unwrap();
    let skin = &g.skins[0];
    assert_eq!(skin.skeleton.names()[0], "Hips");
    assert_eq!(skin.animations.len(), 1);
    assert_eq!(
        skin.animations[0].clip.num_frames(),
        osteon::builtin::walker().num_frames()
    );
}

#[test]
fn skeleton_of_a_gltf_character_takes_every_mesh_at_rest() {
    // RiggedFigure's mesh is Z up in its own space; at rest in the world (the figure
    // the command now takes) it stands along Y, so the default axes find the humanoid.
    let Some(rf) = shared("mesh/RiggedFigure.glb") else {
        return;
    };
    let dir = scratch("skeleton-gltf");
    let out = dir.join("rf.bvh");
    let o = osteon(&["skeleton", &rf, "-o", out.to_str().unwrap()]);
    let err = text(&o).1;
    assert!(o.status.success(), "{err}");
    assert!(err.contains("humanoid: APose"), "{err}");
    let found = osteon::io::bvh::read_bvh(&out).unwrap().clip;
    let rest = osteon::rig::rest_positions(found.skeleton());
    let at = |n: &str| rest[found.skeleton().find(n).unwrap()];
    assert!(
        at("Head").y > at("Hips").y + 0.4,
        "{} {}",
        at("Head"),
        at("Hips")
    );
    // RobotExpressive: its 14 meshes together (the first alone is a foot): the
    // skeleton found spans most of the figure's height (the fit does not take it for a
    // humanoid: hands against the legs, rods for arms; its curve skeleton is written).
    let robot = shared("mesh/RobotExpressive.glb").unwrap();
    let out = dir.join("r.bvh");
    let o = osteon(&["skeleton", &robot, "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o).1);
    let g = osteon::io::gltf::read_gltf(&robot).unwrap();
    let (lo, hi) = osteon::deform::scene::scene_mesh(&g, None, 0.0, osteon::skin::Method::Lbs)
        .unwrap()
        .bounds()
        .unwrap();
    let found = osteon::io::bvh::read_bvh(&out).unwrap().clip;
    let ys: Vec<f32> = osteon::rig::rest_positions(found.skeleton())
        .iter()
        .map(|p| p.y)
        .collect();
    let span =
        ys.iter().copied().fold(f32::MIN, f32::max) - ys.iter().copied().fold(f32::MAX, f32::min);
    assert!(span > 0.6 * (hi.y - lo.y), "{span} of {}", hi.y - lo.y);
}

#[test]
fn skeleton_refuses_bad_axes_outputs_and_empty_meshes() {
    let dir = scratch("skeleton-bad");
    let empty = dir.join("points.obj");
    std::fs::write(&empty, "v 0 0 0\nv 1 0 0\nv 0 1 0\n").unwrap();
    let out = dir.join("s.bvh");
    let o = osteon(&[
        "skeleton",
        empty.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = text(&o).1;
    assert!(
        err.contains("points.obj") && err.contains("no triangle"),
        "{err}"
    );
    assert!(!out.exists(), "nothing written");
    for args in [
        vec!["--up", "q"],
        vec!["--up", "y", "--front", "-y"],
        vec!["-o", "s.txt"],
        vec!["--curve", "c.csv"],
        vec!["--png", "p.jpg"],
    ] {
        let mut all = vec![
            "skeleton",
            empty.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ];
        all.extend(args.iter().copied());
        let o = osteon(&all);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o).1);
    }
    let o = osteon(&[
        "rig",
        empty.to_str().unwrap(),
        out.to_str().unwrap(),
        "--auto-skeleton",
        "-o",
        dir.join("x.glb").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o).1);
}

#[test]
fn muscles_are_placed_on_a_humanoid_and_written_as_json() {
    let dir = scratch("muscles");
    let walker = dir.join("walker.bvh");
    assert!(osteon(&["example", "walker", walker.to_str().unwrap()])
        .status
        .success());
    let out = dir.join("m.json");
    let o = osteon(&[
        "muscles",
        walker.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let list = v["muscles"].as_array().unwrap();
    assert_eq!(list.len(), 18);
    // Each between two of the walker's joints, the biceps from the upper arm to the forearm.
    let biceps = list.iter().find(|m| m["name"] == "biceps_l").unwrap();
    assert_eq!(biceps["origin"]["joint"], "LeftArm");
    assert_eq!(biceps["insertion"]["joint"], "LeftForeArm");
    assert!(biceps["radius"].as_f64().unwrap() > 0.0);
    // Not a humanoid by its names: exit 1, nothing written; a wrong output: exit 2.
    if let Some(fox) = shared("mesh/Fox.glb") {
        let bad = dir.join("fox.json");
        let o = osteon(&["muscles", &fox, "-o", bad.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1));
        assert!(text(&o).1.contains("no humanoid limbs"));
        assert!(!bad.exists());
    }
    let o = osteon(&[
        "muscles",
        walker.to_str().unwrap(),
        "-o",
        dir.join("m.txt").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let o = osteon(&[
        "muscles",
        walker.to_str().unwrap(),
        "--front",
        "w",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}
