//! The BVH reader on files the project wrote, one quirk each (tests/data/).

mod common;

use common::test_file;
use glam::{Mat4, Quat, Vec3};
use osteon::io::bvh::{read_bvh, read_bvh_with, validate_bvh, Policy, ReadOptions, WarningKind};
use osteon::io::Error;
use osteon::{forward_kinematics, Axis, PositionMode};

fn read(name: &str) -> osteon::io::bvh::Bvh {
    read_bvh(test_file(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn parse_error(name: &str, options: &ReadOptions) -> osteon::io::ParseError {
    match read_bvh_with(test_file(name), options) {
        Err(Error::Parse(e)) => e,
        Err(e) => panic!("{name}: not a parse error: {e}"),
        Ok(_) => panic!("{name}: read without error"),
    }
}

fn positions(clip: &osteon::Clip, frame: usize) -> Vec<Vec3> {
    let mut m = vec![Mat4::IDENTITY; clip.num_joints()];
    forward_kinematics(clip.skeleton(), clip.frame(frame), &mut m).unwrap();
    m.iter().map(|m| m.w_axis.truncate()).collect()
}

fn near(a: Vec3, b: Vec3) -> bool {
    a.abs_diff_eq(b, 1e-4)
}

fn deg(axis: Vec3, d: f32) -> Quat {
    Quat::from_axis_angle(axis, d.to_radians())
}

#[test]
fn lecture_arm_positions_in_closed_form() {
    let b = read("lecture_arm.bvh");
    let sk = b.clip.skeleton();
    assert_eq!(
        sk.names(),
        [
            "Bras",
            "AvantBras",
            "PinceHaut",
            "PinceHaut_end",
            "PinceBas",
            "PinceBas_end"
        ]
    );
    assert_eq!(sk.dof(1), (1, 0));
    assert_eq!(b.clip.num_frames(), 3);
    let p = positions(&b.clip, 2);
    assert!(near(p[0], Vec3::new(20.0, 20.0, 0.0)));
    // Bras turned 90° about Z carries the forearm straight up.
    assert!(near(p[1], Vec3::new(20.0, 100.0, 0.0)), "{:?}", p[1]);
    // 90 - 90 = 0: the fingers start level, the upper one turned 30°.
    assert!(near(p[2], Vec3::new(70.0, 100.0, 0.0)));
    let (s, c) = 30f32.to_radians().sin_cos();
    let tip = Vec3::new(70.0 + 20.0 * c - 4.0 * s, 100.0 + 20.0 * s + 4.0 * c, 0.0);
    assert!(near(p[3], tip), "{:?} vs {tip:?}", p[3]);
}

#[test]
fn line_endings_crlf_and_lone_cr_read_the_same() {
    let lf = read("lecture_arm.bvh");
    for name in ["lecture_arm_crlf.bvh", "lecture_arm_cr.bvh"] {
        let other = read(name);
        assert_eq!(other.clip, lf.clip, "{name}");
    }
    // Line numbers count CR line endings too.
    let mut text = std::fs::read(test_file("lecture_arm_cr.bvh")).unwrap();
    let at = text.len() - 2; // inside the last frame line
    text[at] = b'x';
    let e = osteon::io::bvh::parse_bvh(&text, &ReadOptions::default()).unwrap_err();
    assert_eq!(e.line, 35, "{e}");
}

#[test]
fn a_byte_order_mark_is_skipped() {
    let dir = common::scratch("bom");
    let path = dir.join("bom.bvh");
    let mut bytes = vec![0xef, 0xbb, 0xbf];
    bytes.extend(std::fs::read(test_file("lecture_arm.bvh")).unwrap());
    std::fs::write(&path, bytes).unwrap();
    assert_eq!(read_bvh(&path).unwrap().clip, read("lecture_arm.bvh").clip);
}

#[test]
fn several_roots() {
    let b = read("multi_root.bvh");
    let sk = b.clip.skeleton();
    assert_eq!(sk.roots().collect::<Vec<_>>(), vec![0, 2]);
    assert_eq!(sk.names(), ["A", "A_end", "B", "B1", "B1_end"]);
    let p = positions(&b.clip, 1);
    assert!(near(p[0], Vec3::new(4.0, 5.0, 6.0)));
    assert!(near(p[1], Vec3::new(4.0, 6.0, 6.0)));
    // B turned 90° about Y: +X goes to -Z.
    assert!(near(p[3], Vec3::new(5.0, 0.0, -1.0)), "{:?}", p[3]);
    assert!(near(p[4], Vec3::new(5.0, 0.0, -2.0)));
}

#[test]
fn channels_in_any_order_on_any_joint() {
    let b = read("channel_layouts.bvh");
    let sk = b.clip.skeleton();
    let dof: Vec<_> = (0..sk.len()).map(|j| sk.dof(j)).collect();
    assert_eq!(dof, [(3, 3), (0, 0), (2, 0), (2, 2), (0, 1), (0, 0)]);
    assert_eq!(sk.channels(3).rotation_axes(), [Axis::Z, Axis::X]);
    let f = b.clip.frame(0);
    let (x, y, z) = (Vec3::X, Vec3::Y, Vec3::Z);
    let same = |a: Quat, b: Quat| a.dot(b).abs() > 1.0 - 1e-6;
    assert!(near(f.translations[0], Vec3::new(1.0, 2.0, 3.0)));
    assert!(same(
        f.rotations[0],
        deg(y, 10.0) * deg(z, 20.0) * deg(x, 30.0)
    ));
    assert!(same(f.rotations[1], Quat::IDENTITY));
    assert!(same(f.rotations[2], deg(x, 45.0) * deg(y, -30.0)));
    assert!(same(f.rotations[3], deg(z, 90.0) * deg(x, -90.0)));
    // Position channels replace the OFFSET components they name, on any joint.
    assert!(near(f.translations[3], Vec3::new(0.0, 7.0, 8.0)));
    assert!(near(f.translations[4], Vec3::new(9.0, 2.0, 3.0)));
    let add = ReadOptions {
        positions: PositionMode::Add,
        ..ReadOptions::default()
    };
    let b = read_bvh_with(test_file("channel_layouts.bvh"), &add).unwrap();
    let f = b.clip.frame(0);
    assert!(near(f.translations[3], Vec3::new(0.0, 17.0, 8.0)));
    assert!(near(f.translations[4], Vec3::new(10.0, 2.0, 3.0)));
}

#[test]
fn tokens_not_lines() {
    let b = read("token_quirks.bvh");
    let sk = b.clip.skeleton();
    assert_eq!(
        sk.names(),
        [
            "mixamorig:Hips",
            "mixamorig:LeftUpLeg.001",
            "Knee-2",
            "Knee-2_tip"
        ]
    );
    assert_eq!(sk.offset(1), Vec3::new(1e-5, -4.0020632e-7, 2.0));
    assert!(sk.offset(0).z.is_sign_negative(), "-0 keeps its sign");
    assert_eq!(b.clip.num_frames(), 2);
    assert_eq!(b.clip.frame_time(), 0.0083333);
    assert_eq!(sk.channels(1).rotation_axes(), [Axis::Z, Axis::X, Axis::Y]);
    let v = b.clip.channel_values();
    assert_eq!(
        &v[..10],
        &[0.0, 90.0, 0.0, 0.0, 0.0, 0.0, 10.0, 20.0, 30.0, -45.0]
    );
    assert_eq!(v[10..13], [1.5, 90.5, -0.0]);
    assert_eq!(b.clip.translations()[4], Vec3::new(1.5, 90.5, 0.0));
}

#[test]
fn duplicate_names_are_an_error_naming_both_lines_or_renamed() {
    let e = parse_error("duplicate_names.bvh", &ReadOptions::default());
    assert_eq!((e.line, e.column), (15, 3), "{e}");
    assert!(e.message.contains("line 6"), "{e}");
    assert!(e.to_string().contains("duplicate_names.bvh:15:3:"), "{e}");
    let b = read_bvh_with(test_file("duplicate_names.bvh"), &ReadOptions::lenient()).unwrap();
    assert_eq!(b.clip.skeleton().name(3), "Leg_2");
    assert!(b.warnings.iter().any(|w| matches!(&w.kind,
        WarningKind::RenamedDuplicate { renamed, first_line: 6, .. } if renamed == "Leg_2")));
}

#[test]
fn more_frame_lines_than_declared_are_read_with_a_warning() {
    let b = read("extra_frames.bvh");
    assert_eq!(b.clip.num_frames(), 3);
    assert_eq!(b.declared_frames, 2);
    assert!(b.warnings.iter().any(|w| w.kind
        == WarningKind::ExtraFrames {
            declared: 2,
            read: 3
        }));
    let e = parse_error("extra_frames.bvh", &ReadOptions::strict());
    assert!(
        e.message.contains("declares 2") && e.message.contains("3 frame lines"),
        "{e}"
    );
}

#[test]
fn truncated_file_is_an_error_naming_where_the_data_ended() {
    let e = parse_error("truncated.bvh", &ReadOptions::default());
    assert_eq!(e.line, 35, "{e}");
    assert!(
        e.message.contains("after 3 frames") && e.message.contains("declares 5"),
        "{e}"
    );
    let b = read_bvh_with(test_file("truncated.bvh"), &ReadOptions::lenient()).unwrap();
    assert_eq!(b.clip.num_frames(), 3);
    assert!(b.warnings.iter().any(|w| w.kind
        == WarningKind::MissingFrames {
            declared: 5,
            read: 3
        }));
}

#[test]
fn frame_line_with_wrong_count_names_line_and_both_counts() {
    let e = parse_error("bad_value_count.bvh", &ReadOptions::default());
    assert_eq!(e.line, 34, "{e}");
    assert!(
        e.message.contains("3 values") && e.message.contains("4 channels"),
        "{e}"
    );
    // validate lists every bad line, not only the first.
    let bytes = std::fs::read(test_file("bad_value_count.bvh")).unwrap();
    let r = validate_bvh(&bytes, &ReadOptions::default());
    let lines: Vec<usize> = r.errors.iter().map(|e| e.line).collect();
    assert_eq!(lines, [34, 35], "{:?}", r.errors);
}

#[test]
fn zero_frames_and_no_motion_are_valid_skeletons() {
    let b = read("zero_frames.bvh");
    assert_eq!(b.clip.num_frames(), 0);
    assert_eq!(b.clip.duration(), 0.0);
    let mut pose = osteon::Pose::identity(b.clip.num_joints());
    assert_eq!(
        b.clip.sample(0.0, osteon::Wrap::Clamp, &mut pose),
        Err(osteon::ClipError::NoFrames)
    );
    let b = read("arm_hierarchy_only.bvh");
    assert_eq!(b.clip.num_frames(), 0);
    assert_eq!(b.clip.num_joints(), 6);
    assert!(b.warnings.iter().any(|w| w.kind == WarningKind::NoMotion));
}

#[test]
fn frame_time_must_be_positive() {
    for (name, found) in [
        ("zero_frame_time.bvh", "found 0"),
        ("negative_frame_time.bvh", "found -0.01"),
    ] {
        let e = parse_error(name, &ReadOptions::default());
        assert_eq!(e.line, 32, "{e}");
        assert!(
            e.message.contains("positive frame time") && e.message.contains(found),
            "{e}"
        );
    }
}

#[test]
fn bad_numbers_name_line_column_and_token() {
    for (name, line, col, token) in [
        ("nan_value.bvh", 34, 3, "'nan'"),
        ("inf_value.bvh", 33, 5, "'inf'"),
        ("garbage_value.bvh", 33, 5, "'1.5x'"),
        ("junk_in_frames.bvh", 25, 26, "'MOTION'"),
    ] {
        let e = parse_error(name, &ReadOptions::default());
        assert_eq!((e.line, e.column), (line, col), "{name}: {e}");
        assert!(
            e.message.contains("expected a finite number") && e.message.contains(token),
            "{e}"
        );
    }
}

#[test]
fn empty_file() {
    let e = parse_error("empty.bvh", &ReadOptions::default());
    assert_eq!((e.line, e.column), (1, 1));
    assert!(
        e.message
            .contains("expected HIERARCHY, found the end of the file"),
        "{e}"
    );
}

#[test]
fn position_channels_replace_offset_by_default_and_add_as_an_option() {
    let b = read("root_offset_positions.bvh");
    let ambiguous: Vec<_> = b
        .warnings
        .iter()
        .filter_map(|w| match &w.kind {
            WarningKind::AmbiguousPositions { joint } => Some(joint.as_str()),
            _ => None,
        })
        .collect();
    assert_eq!(ambiguous, ["Hips", "Chest"]);
    let p = positions(&b.clip, 0);
    assert!(near(p[0], Vec3::new(10.0, 95.0, 20.0)));
    assert!(near(p[1], Vec3::new(10.0, 116.0, 20.0)));
    let add = ReadOptions {
        positions: PositionMode::Add,
        ..ReadOptions::default()
    };
    let b = read_bvh_with(test_file("root_offset_positions.bvh"), &add).unwrap();
    let p = positions(&b.clip, 0);
    assert!(near(p[0], Vec3::new(11.0, 195.0, 22.0)));
    assert!(near(p[1], Vec3::new(11.0, 236.0, 22.0)));
}

#[test]
fn hierarchy_errors_say_what_was_expected() {
    let cases: [(&[u8], usize, usize, &str); 8] = [
        (
            b"HIERARCHY\nJOINT x\n",
            2,
            1,
            "expected ROOT or MOTION, found 'JOINT'",
        ),
        (b"HIERARCHY\nROOT\n{", 2, 1, "expected a joint name"),
        (
            b"HIERARCHY\nROOT a\nOFFSET",
            3,
            1,
            "expected '{' to open joint 'a'",
        ),
        (
            b"HIERARCHY\nROOT a {\n OFFSET 1 2\n}",
            4,
            1,
            "OFFSET value 3 of 3",
        ),
        (
            b"HIERARCHY\nROOT a {\n CHANNELS 7",
            3,
            11,
            "channel count from 0 to 6",
        ),
        (
            b"HIERARCHY\nROOT a {\n CHANNELS 2 Xrotation Wrotation",
            3,
            23,
            "channel 2 of 2",
        ),
        (
            b"HIERARCHY\nROOT a {\n CHANNELS 2 Xrotation Xrotation",
            3,
            13,
            "listed twice",
        ),
        (
            b"HIERARCHY\nROOT a {\n CHANNELS 0\n}",
            4,
            1,
            "closes without an OFFSET",
        ),
    ];
    for (text, line, col, what) in cases {
        let e = osteon::io::bvh::parse_bvh(text, &ReadOptions::default()).unwrap_err();
        assert_eq!((e.line, e.column), (line, col), "{e}");
        assert!(e.message.contains(what), "{e} (wanted {what})");
    }
    let opts = ReadOptions {
        duplicate_names: Policy::Error,
        ..ReadOptions::default()
    };
    let e = osteon::io::bvh::parse_bvh(
        b"HIERARCHY\nROOT a {\nOFFSET 0 0 0\n}\nMOTION\nFrames: x",
        &opts,
    )
    .unwrap_err();
    assert!(e.message.contains("whole number of frames"), "{e}");
}

/// A BVH text of `frames` lines (two joints, 4 channels), `end` line endings, with
/// varied numbers; large ones are read in pieces on all cores (feature `parallel`).
fn big_bvh(frames: usize, end: &str) -> (String, Vec<f32>) {
    let head = [
        "HIERARCHY",
        "ROOT Hips",
        "{",
        " OFFSET 0 0 0",
        " CHANNELS 3 Xposition Yposition Zposition",
        " JOINT Leg",
        " {",
        "  OFFSET 0 -10 0",
        "  CHANNELS 1 Zrotation",
        "  End Site",
        "  {",
        "   OFFSET 0 -10 0",
        "  }",
        " }",
        "}",
        "MOTION",
    ];
    let mut text = head.join(end) + end;
    text += &format!("Frames: {frames}{end}Frame Time: 0.01{end}");
    let mut values = Vec::new();
    for f in 0..frames {
        let row = [
            format!("{:.4}", f as f32 * 0.37 - 500.0),
            format!("{}", f % 17),
            format!("-{}.{:03}", f % 1000, f % 7),
            format!("{:.6}", (f as f32 * 0.731).sin() * 180.0),
        ];
        values.extend(row.iter().map(|s| s.parse::<f32>().unwrap()));
        text += &row.join(if f % 3 == 0 { "\t" } else { " " });
        text += end;
    }
    (text, values)
}

#[test]
fn large_files_read_the_same_values_as_a_naive_parse() {
    for end in ["\n", "\r\n", "\r"] {
        let (text, want) = big_bvh(40_000, end);
        assert!(text.len() > 1 << 20);
        let b = osteon::io::bvh::parse_bvh(text.as_bytes(), &ReadOptions::default()).unwrap();
        assert_eq!(b.clip.num_frames(), 40_000, "{end:?}");
        assert_eq!(b.clip.channel_values().as_ref(), &want[..], "{end:?}");
        assert!(b.warnings.is_empty(), "{:?}", b.warnings);
    }
}

#[test]
fn large_files_name_every_bad_line_where_it_is() {
    let (text, _) = big_bvh(40_000, "\n");
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    // Frame lines start at line 19 (1-based). Spoil three of them, far apart, and
    // leave a blank line that is not an error.
    let bad = [19 + 5, 19 + 20_000, 19 + 39_999];
    lines[bad[0] - 1] = "1 2 3".into();
    lines[bad[1] - 1] = "1 2 x 4".into();
    lines[bad[2] - 1] += " 5";
    lines.insert(19 + 30_000 - 1, String::new());
    let text = lines.join("\n") + "\n";
    let e = osteon::io::bvh::parse_bvh(text.as_bytes(), &ReadOptions::default()).unwrap_err();
    assert_eq!(e.line, bad[0], "{e}");
    let r = validate_bvh(text.as_bytes(), &ReadOptions::default());
    let found: Vec<usize> = r.errors.iter().map(|e| e.line).collect();
    // The blank line moved the last bad one down.
    assert_eq!(found, [bad[0], bad[1], bad[2] + 1], "{:?}", r.errors);
    assert_eq!(r.errors[1].column, 5, "{}", r.errors[1]);
}

#[test]
fn large_truncated_files_say_where_the_data_ended() {
    let (text, _) = big_bvh(40_000, "\r\n");
    let text = text.replace("Frames: 40000", "Frames: 40010");
    let e = osteon::io::bvh::parse_bvh(text.as_bytes(), &ReadOptions::default()).unwrap_err();
    assert_eq!(e.line, 18 + 40_000, "{e}");
    assert!(e.message.contains("after 40000 frames"), "{e}");
}

#[test]
fn lenient_reads_the_frames_before_a_line_cut_in_the_middle() {
    for end in ["\n", "\r\n", "\r"] {
        for (frames, cut) in [(5usize, 4usize), (40_000, 39_000)] {
            let (text, want) = big_bvh(frames, end);
            // Cut the file inside the value after the first of frame line `cut` (0-based).
            let line_start: usize = text.split_inclusive(end).take(18 + cut).map(str::len).sum();
            let first = text[line_start..].find([' ', '\t']).unwrap();
            let text = &text[..line_start + first + 3];
            let e =
                osteon::io::bvh::parse_bvh(text.as_bytes(), &ReadOptions::default()).unwrap_err();
            assert_eq!(e.line, 19 + cut, "{end:?}: {e}");
            let b = osteon::io::bvh::parse_bvh(text.as_bytes(), &ReadOptions::lenient())
                .unwrap_or_else(|e| panic!("{end:?} {frames}: {e}"));
            assert_eq!(b.clip.num_frames(), cut, "{end:?}");
            assert_eq!(b.clip.channel_values().as_ref(), &want[..cut * 4]);
            let cut_warning = b
                .warnings
                .iter()
                .find(|w| {
                    matches!(
                        w.kind,
                        WarningKind::CutFrameLine {
                            values: 2,
                            channels: 4
                        }
                    )
                })
                .unwrap_or_else(|| panic!("{:?}", b.warnings));
            assert_eq!(cut_warning.line, Some(19 + cut), "{end:?}");
            assert!(b
                .warnings
                .iter()
                .any(|w| matches!(w.kind, WarningKind::MissingFrames { .. })));
        }
    }
    // A short line that is not the last is still an error, lenient or not.
    let (text, _) = big_bvh(5, "\n");
    let mut lines: Vec<&str> = text.lines().collect();
    lines[19] = "1 2";
    let text = lines.join("\n") + "\n";
    assert!(osteon::io::bvh::parse_bvh(text.as_bytes(), &ReadOptions::lenient()).is_err());
}
