//! A joint's animation channels, as a BVH `CHANNELS` line lists them: up to six of
//! `Xposition Yposition Zposition Xrotation Yrotation Zrotation`, each at most once, in
//! any order. The order of the rotation channels is the joint's Euler order.

use crate::math::Axis;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    Position(Axis),
    Rotation(Axis),
}

impl Channel {
    /// The BVH name, `Xposition` ... `Zrotation`.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Position(Axis::X) => "Xposition",
            Channel::Position(Axis::Y) => "Yposition",
            Channel::Position(Axis::Z) => "Zposition",
            Channel::Rotation(Axis::X) => "Xrotation",
            Channel::Rotation(Axis::Y) => "Yrotation",
            Channel::Rotation(Axis::Z) => "Zrotation",
        }
    }

    /// Parses a BVH channel name, in any letter case.
    pub fn parse(name: &[u8]) -> Option<Channel> {
        if name.len() != 9 {
            return None;
        }
        let axis = match name[0].to_ascii_lowercase() {
            b'x' => Axis::X,
            b'y' => Axis::Y,
            b'z' => Axis::Z,
            _ => return None,
        };
        let rest = &name[1..];
        if rest.eq_ignore_ascii_case(b"position") {
            Some(Channel::Position(axis))
        } else if rest.eq_ignore_ascii_case(b"rotation") {
            Some(Channel::Rotation(axis))
        } else {
            None
        }
    }
}

/// The channels of one joint in file order; no channel twice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct ChannelLayout {
    channels: [Option<Channel>; 6],
    len: u8,
    rotation_axes: [Option<Axis>; 3],
    rotations: u8,
}

impl ChannelLayout {
    pub const NONE: ChannelLayout = ChannelLayout {
        channels: [None; 6],
        len: 0,
        rotation_axes: [None; 3],
        rotations: 0,
    };

    /// Builds a layout; `Err(channel)` names the first channel listed twice.
    pub fn new(list: &[Channel]) -> Result<ChannelLayout, Channel> {
        let mut l = ChannelLayout::NONE;
        for &c in list {
            if l.channels().any(|d| d == c) {
                return Err(c);
            }
            l.channels[l.len as usize] = Some(c);
            l.len += 1;
            if let Channel::Rotation(a) = c {
                l.rotation_axes[l.rotations as usize] = Some(a);
                l.rotations += 1;
            }
        }
        Ok(l)
    }

    /// Three position channels then `rotation` order: the usual root layout.
    pub fn root(rotation: [Axis; 3]) -> ChannelLayout {
        let mut v: Vec<Channel> = [Axis::X, Axis::Y, Axis::Z]
            .into_iter()
            .map(Channel::Position)
            .collect();
        v.extend(rotation.into_iter().map(Channel::Rotation));
        ChannelLayout::new(&v).expect("distinct channels")
    }

    /// Rotation channels only, in the order given.
    pub fn rotation(axes: &[Axis]) -> ChannelLayout {
        let v: Vec<Channel> = axes.iter().copied().map(Channel::Rotation).collect();
        ChannelLayout::new(&v).expect("distinct channels")
    }

    pub fn len(&self) -> usize {
        self.len as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn channels(&self) -> impl Iterator<Item = Channel> + '_ {
        self.channels[..self.len as usize].iter().flatten().copied()
    }

    /// The Euler order: rotation axes in the order they are listed.
    pub fn rotation_axes(&self) -> Vec<Axis> {
        self.rotation_axes[..self.rotations as usize]
            .iter()
            .flatten()
            .copied()
            .collect()
    }

    /// The rotation axes into a fixed array, for hot loops: `(axes, count)`.
    pub fn rotation_axes_array(&self) -> ([Axis; 3], usize) {
        let mut a = [Axis::X; 3];
        for (i, ax) in self.rotation_axes.iter().flatten().enumerate() {
            a[i] = *ax;
        }
        (a, self.rotations as usize)
    }

    /// Rotational degrees of freedom: the number of rotation channels.
    pub fn rotation_dof(&self) -> usize {
        self.rotations as usize
    }

    /// Translational degrees of freedom: the number of position channels.
    pub fn translation_dof(&self) -> usize {
        self.len() - self.rotation_dof()
    }

    pub fn has_position(&self) -> bool {
        self.translation_dof() > 0
    }
}

impl std::fmt::Display for ChannelLayout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let names: Vec<&str> = self.channels().map(Channel::name).collect();
        write!(f, "{}", names.join(" "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_names_in_any_case_and_rejects_others() {
        assert_eq!(
            Channel::parse(b"Xrotation"),
            Some(Channel::Rotation(Axis::X))
        );
        assert_eq!(
            Channel::parse(b"zPOSITION"),
            Some(Channel::Position(Axis::Z))
        );
        assert_eq!(Channel::parse(b"Wrotation"), None);
        assert_eq!(Channel::parse(b"Xrot"), None);
    }

    #[test]
    fn layout_counts_and_order() {
        let l = ChannelLayout::root([Axis::Z, Axis::X, Axis::Y]);
        assert_eq!(l.len(), 6);
        assert_eq!(l.rotation_axes(), vec![Axis::Z, Axis::X, Axis::Y]);
        assert_eq!(l.translation_dof(), 3);
        assert_eq!(
            l.to_string(),
            "Xposition Yposition Zposition Zrotation Xrotation Yrotation"
        );
        let dup = ChannelLayout::new(&[Channel::Rotation(Axis::X), Channel::Rotation(Axis::X)]);
        assert_eq!(dup, Err(Channel::Rotation(Axis::X)));
    }
}
