//! The BVH writer: the hierarchy with each joint's channel layout as it came, then
//! the frames. Floats are written as the shortest text that reads back to the same
//! f32 (ryu), so read, write, read gives the same numbers; the frame time as the
//! shortest text for its f64, so 1/120 s stays 1/120 s.

use crate::clip::Clip;
use crate::io::atomic::write_atomic;
use crate::io::Error;
use crate::skeleton::Skeleton;
use std::io::Write;
use std::path::Path;

const MAX_INDENT: usize = 32;

/// The clip made writable as BVH when its skeleton has no channels (it came from
/// glTF): rest rotations folded into the motion (BVH joints rest unrotated), roots and
/// joints whose translation moves given position channels, every joint three rotation
/// channels in `order`; scales
/// are dropped (BVH has none). A clip that has channels is returned as it is.
pub fn with_bvh_channels(clip: &Clip, order: [crate::math::Axis; 3]) -> Clip {
    let sk = clip.skeleton();
    if sk.channel_count() > 0 {
        return clip.clone();
    }
    let joints: Vec<crate::skeleton::JointDef> = (0..sk.len())
        .map(|j| {
            let f = clip.num_frames();
            let moves = (0..f).any(|k| clip.frame(k).translations[j] != sk.offset(j));
            let channels = if sk.is_end_site(j) {
                crate::channels::ChannelLayout::NONE
            } else if sk.parent(j).is_none() || moves {
                crate::channels::ChannelLayout::root(order)
            } else {
                crate::channels::ChannelLayout::rotation(&order)
            };
            crate::skeleton::JointDef {
                name: sk.name(j).to_string(),
                parent: sk.parent(j),
                rest: crate::math::Transform::from_translation(sk.offset(j)),
                channels,
                end_site: sk.is_end_site(j),
            }
        })
        .collect();
    let skeleton = Skeleton::new(joints).expect("the same tree as a valid skeleton");
    Clip::new(
        skeleton,
        clip.frame_time(),
        clip.rotations().to_vec(),
        clip.translations().to_vec(),
    )
    .expect("the same sizes")
}

/// Writes `clip` to `path` through a temporary file (see [`write_atomic`]).
pub fn write_bvh(path: impl AsRef<Path>, clip: &Clip) -> Result<(), Error> {
    write_atomic(path.as_ref(), |w| write_bvh_to(w, clip))
}

/// Appends the shortest round-trip text of `v`, without a trailing ".0".
fn push_f32(out: &mut Vec<u8>, buf: &mut ryu::Buffer, v: f32) {
    let s = buf.format_finite(v).as_bytes();
    out.extend_from_slice(s.strip_suffix(b".0").unwrap_or(s));
}

/// Indentation, capped so that a pathologically deep tree does not make the text grow
/// with the square of its depth.
fn tabs(out: &mut Vec<u8>, n: usize) {
    out.extend(std::iter::repeat_n(b'\t', n.min(MAX_INDENT)));
}

/// Joints in depth-first order, children in index order: the order of a BVH file.
fn depth_first(sk: &Skeleton) -> Vec<usize> {
    let mut order = Vec::with_capacity(sk.len());
    let mut stack: Vec<usize> = sk.roots().collect();
    stack.reverse();
    while let Some(j) = stack.pop() {
        order.push(j);
        let mut kids: Vec<usize> = sk.children(j).collect();
        kids.reverse();
        stack.extend(kids);
    }
    order
}

fn write_hierarchy(out: &mut Vec<u8>, sk: &Skeleton, order: &[usize]) {
    let mut buf = ryu::Buffer::new();
    out.extend_from_slice(b"HIERARCHY\n");
    // Close the blocks of joints whose subtree has ended before writing the next one.
    let mut open: Vec<usize> = Vec::new();
    let close_to = |out: &mut Vec<u8>, open: &mut Vec<usize>, parent: Option<usize>| {
        while let Some(&top) = open.last() {
            if Some(top) == parent {
                break;
            }
            open.pop();
            tabs(out, open.len());
            out.extend_from_slice(b"}\n");
        }
    };
    for &j in order {
        let parent = sk.parent(j);
        close_to(out, &mut open, parent);
        let depth = open.len();
        tabs(out, depth);
        if sk.is_end_site(j) {
            out.extend_from_slice(b"End Site");
            let default = format!("{}_end", sk.name(parent.expect("end sites have a parent")));
            if sk.name(j) != default {
                out.push(b' ');
                out.extend_from_slice(sk.name(j).as_bytes());
            }
        } else {
            out.extend_from_slice(if parent.is_none() {
                b"ROOT "
            } else {
                b"JOINT "
            });
            out.extend_from_slice(sk.name(j).as_bytes());
        }
        out.push(b'\n');
        tabs(out, depth);
        out.extend_from_slice(b"{\n");
        tabs(out, depth + 1);
        out.extend_from_slice(b"OFFSET");
        for v in sk.offset(j).to_array() {
            out.push(b' ');
            push_f32(out, &mut buf, v);
        }
        out.push(b'\n');
        if !sk.is_end_site(j) {
            tabs(out, depth + 1);
            let layout = sk.channels(j);
            out.extend_from_slice(format!("CHANNELS {}", layout.len()).as_bytes());
            for c in layout.channels() {
                out.push(b' ');
                out.extend_from_slice(c.name().as_bytes());
            }
            out.push(b'\n');
        }
        open.push(j);
    }
    close_to(out, &mut open, None);
}

/// Writes `clip` as BVH text to `w`.
pub fn write_bvh_to(w: &mut dyn Write, clip: &Clip) -> std::io::Result<()> {
    let sk = clip.skeleton();
    let order = depth_first(sk);
    let mut out = Vec::with_capacity(1 << 16);
    write_hierarchy(&mut out, sk, &order);
    out.extend_from_slice(format!("MOTION\nFrames: {}\n", clip.num_frames()).as_bytes());
    let mut buf = ryu::Buffer::new();
    out.extend_from_slice(b"Frame Time: ");
    out.extend_from_slice(buf.format_finite(clip.frame_time()).as_bytes());
    out.push(b'\n');
    // Where each joint's channels start in a frame row (skeleton order).
    let mut start = Vec::with_capacity(sk.len());
    let mut acc = 0;
    for j in 0..sk.len() {
        start.push(acc);
        acc += sk.channels(j).len();
    }
    let per_frame = acc;
    let values = clip.channel_values();
    if per_frame > 0 {
        for row in values.chunks_exact(per_frame) {
            let mut first = true;
            for &j in &order {
                for &v in &row[start[j]..start[j] + sk.channels(j).len()] {
                    if !first {
                        out.push(b' ');
                    }
                    first = false;
                    push_f32(&mut out, &mut buf, v);
                }
            }
            out.push(b'\n');
            if out.len() > 1 << 20 {
                w.write_all(&out)?;
                out.clear();
            }
        }
    }
    w.write_all(&out)?;
    w.flush()
}
