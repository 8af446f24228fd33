//! A skeleton: a tree of joints stored as flat arrays in depth-first order.
//!
//! Every joint's parent comes before it (`parents[i] < i`), so one forward pass over the
//! arrays visits parents first: forward kinematics needs no recursion. Several roots
//! are allowed. End sites (the BVH `End Site` blocks) are kept as flagged leaf joints
//! with no channels, because they carry the bone length of the last joint of a chain.

use crate::channels::ChannelLayout;
use crate::math::Transform;
use glam::Vec3;
use std::collections::HashMap;

/// `parents()` holds this for a root.
pub const NO_PARENT: i32 = -1;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SkeletonError {
    #[error("joint {index} ('{name}') has parent {parent}, which does not come before it")]
    ParentOrder {
        index: usize,
        name: String,
        parent: usize,
    },
    #[error("joint name '{name}' is used by joints {first} and {second}")]
    DuplicateName {
        name: String,
        first: usize,
        second: usize,
    },
    #[error("joint {index} ('{name}') is a child of end site {parent}; end sites are leaves")]
    ChildOfEndSite {
        index: usize,
        name: String,
        parent: usize,
    },
    #[error("joint {index} ('{name}') has a rest transform that is not finite")]
    NotFinite { index: usize, name: String },
    #[error("a skeleton has at most {max} joints, this one has {count}")]
    TooManyJoints { count: usize, max: usize },
}

/// One joint as given to [`Skeleton::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct JointDef {
    pub name: String,
    pub parent: Option<usize>,
    /// The local rest (bind) transform; for BVH, the OFFSET as translation.
    pub rest: Transform,
    pub channels: ChannelLayout,
    pub end_site: bool,
}

impl JointDef {
    pub fn new(name: impl Into<String>, parent: Option<usize>, offset: Vec3) -> Self {
        JointDef {
            name: name.into(),
            parent,
            rest: Transform::from_translation(offset),
            channels: ChannelLayout::NONE,
            end_site: false,
        }
    }

    pub fn with_channels(mut self, channels: ChannelLayout) -> Self {
        self.channels = channels;
        self
    }

    pub fn end_site(name: impl Into<String>, parent: usize, offset: Vec3) -> Self {
        JointDef {
            end_site: true,
            ..JointDef::new(name, Some(parent), offset)
        }
    }
}

#[derive(Debug, Clone)]
pub struct Skeleton {
    names: Vec<String>,
    parents: Vec<i32>,
    rest: Vec<Transform>,
    channels: Vec<ChannelLayout>,
    end_site: Vec<bool>,
    // Children of joint i are children[child_start[i]..child_start[i + 1]].
    child_start: Vec<u32>,
    children: Vec<u32>,
    index: HashMap<String, usize>,
}

impl PartialEq for Skeleton {
    fn eq(&self, o: &Self) -> bool {
        self.names == o.names
            && self.parents == o.parents
            && self.rest == o.rest
            && self.channels == o.channels
            && self.end_site == o.end_site
    }
}

impl Skeleton {
    /// Largest joint count: parents are stored as `i32`.
    pub const MAX_JOINTS: usize = i32::MAX as usize;

    /// Validates and builds a skeleton from joints listed parents first.
    pub fn new(joints: Vec<JointDef>) -> Result<Skeleton, SkeletonError> {
        if joints.len() > Self::MAX_JOINTS {
            return Err(SkeletonError::TooManyJoints {
                count: joints.len(),
                max: Self::MAX_JOINTS,
            });
        }
        let n = joints.len();
        let mut index = HashMap::with_capacity(n);
        let mut child_count = vec![0u32; n + 1];
        for (i, j) in joints.iter().enumerate() {
            if let Some(p) = j.parent {
                if p >= i {
                    return Err(SkeletonError::ParentOrder {
                        index: i,
                        name: j.name.clone(),
                        parent: p,
                    });
                }
                if joints[p].end_site {
                    return Err(SkeletonError::ChildOfEndSite {
                        index: i,
                        name: j.name.clone(),
                        parent: p,
                    });
                }
                child_count[p] += 1;
            }
            if !j.rest.is_finite() {
                return Err(SkeletonError::NotFinite {
                    index: i,
                    name: j.name.clone(),
                });
            }
            if let Some(&first) = index.get(&j.name) {
                return Err(SkeletonError::DuplicateName {
                    name: j.name.clone(),
                    first,
                    second: i,
                });
            }
            index.insert(j.name.clone(), i);
        }
        // Prefix sums give each joint's slice of the children array.
        let mut child_start = vec![0u32; n + 1];
        for i in 0..n {
            child_start[i + 1] = child_start[i] + child_count[i];
        }
        let mut fill = child_start.clone();
        let mut children = vec![0u32; n.saturating_sub(1)];
        for (i, j) in joints.iter().enumerate() {
            if let Some(p) = j.parent {
                children[fill[p] as usize] = i as u32;
                fill[p] += 1;
            }
        }
        children.truncate(child_start[n] as usize);
        Ok(Skeleton {
            parents: joints
                .iter()
                .map(|j| j.parent.map_or(NO_PARENT, |p| p as i32))
                .collect(),
            rest: joints.iter().map(|j| j.rest).collect(),
            channels: joints.iter().map(|j| j.channels).collect(),
            end_site: joints.iter().map(|j| j.end_site).collect(),
            names: joints.into_iter().map(|j| j.name).collect(),
            child_start,
            children,
            index,
        })
    }

    /// Number of joints, end sites included.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    pub fn names(&self) -> &[String] {
        &self.names
    }

    pub fn name(&self, joint: usize) -> &str {
        &self.names[joint]
    }

    /// Parent indices, [`NO_PARENT`] for roots; `parents()[i] < i`.
    pub fn parents(&self) -> &[i32] {
        &self.parents
    }

    pub fn parent(&self, joint: usize) -> Option<usize> {
        let p = self.parents[joint];
        (p >= 0).then_some(p as usize)
    }

    /// Local rest (bind) transforms, one per joint.
    pub fn rest(&self) -> &[Transform] {
        &self.rest
    }

    /// The rest translation of a joint relative to its parent (the BVH OFFSET).
    pub fn offset(&self, joint: usize) -> Vec3 {
        self.rest[joint].translation
    }

    pub fn channels(&self, joint: usize) -> &ChannelLayout {
        &self.channels[joint]
    }

    /// Channels per frame, summed over all joints.
    pub fn channel_count(&self) -> usize {
        self.channels.iter().map(|c| c.len()).sum()
    }

    pub fn is_end_site(&self, joint: usize) -> bool {
        self.end_site[joint]
    }

    /// Index of the joint with this exact name.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.index.get(name).copied()
    }

    pub fn children(&self, joint: usize) -> impl ExactSizeIterator<Item = usize> + '_ {
        let (a, b) = (
            self.child_start[joint] as usize,
            self.child_start[joint + 1] as usize,
        );
        self.children[a..b].iter().map(|&c| c as usize)
    }

    pub fn roots(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.len()).filter(|&i| self.parents[i] < 0)
    }

    /// Number of ancestors: 0 for a root.
    pub fn depth(&self, joint: usize) -> usize {
        let mut d = 0;
        let mut j = joint;
        while let Some(p) = self.parent(j) {
            d += 1;
            j = p;
        }
        d
    }

    /// Joints from `from` to `to` along the tree, both included: up from `from` to the
    /// lowest common ancestor, then down to `to`. `None` when they lie in different trees.
    pub fn chain(&self, from: usize, to: usize) -> Option<Vec<usize>> {
        let ancestors = |mut j: usize| {
            let mut v = vec![j];
            while let Some(p) = self.parent(j) {
                v.push(p);
                j = p;
            }
            v
        };
        let up = ancestors(from);
        let down = ancestors(to);
        let common = up.iter().position(|j| down.contains(j))?;
        let lca = up[common];
        let mut chain: Vec<usize> = up[..=common].to_vec();
        let k = down.iter().position(|&j| j == lca)?;
        chain.extend(down[..k].iter().rev());
        Some(chain)
    }

    /// Degrees of freedom of a joint, `(rotation, translation)`, from its channels.
    pub fn dof(&self, joint: usize) -> (usize, usize) {
        let c = &self.channels[joint];
        (c.rotation_dof(), c.translation_dof())
    }

    /// Same joints (names, parents, end sites) in the same order: poses of the two can
    /// be compared joint by joint.
    pub fn same_hierarchy(&self, other: &Skeleton) -> bool {
        self.names == other.names
            && self.parents == other.parents
            && self.end_site == other.end_site
    }

    /// Bones as (parent, child) pairs: one per non-root joint.
    pub fn bones(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        (0..self.len()).filter_map(|i| self.parent(i).map(|p| (p, i)))
    }

    /// The same skeleton with its roots' rest translations moved by `delta`.
    pub fn moved(&self, delta: Vec3) -> Skeleton {
        let mut k = self.clone();
        for i in 0..k.len() {
            if k.parents[i] < 0 {
                k.rest[i].translation += delta;
            }
        }
        k
    }

    /// The same skeleton with every rest translation multiplied by `s`.
    pub fn scaled(&self, s: f32) -> Skeleton {
        let mut k = self.clone();
        for r in &mut k.rest {
            r.translation *= s;
        }
        k
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm() -> Skeleton {
        Skeleton::new(vec![
            JointDef::new("root", None, Vec3::ZERO),
            JointDef::new("a", Some(0), Vec3::X),
            JointDef::new("b", Some(1), Vec3::X),
            JointDef::end_site("b_end", 2, Vec3::X),
            JointDef::new("c", Some(0), Vec3::Y),
            JointDef::new("other_root", None, Vec3::Z),
        ])
        .unwrap()
    }

    #[test]
    fn tree_queries() {
        let s = arm();
        assert_eq!(s.children(0).collect::<Vec<_>>(), vec![1, 4]);
        assert_eq!(s.children(3).count(), 0);
        assert_eq!(s.roots().collect::<Vec<_>>(), vec![0, 5]);
        assert_eq!(s.depth(3), 3);
        assert_eq!(s.chain(3, 4), Some(vec![3, 2, 1, 0, 4]));
        assert_eq!(s.chain(1, 3), Some(vec![1, 2, 3]));
        assert_eq!(s.chain(2, 2), Some(vec![2]));
        assert_eq!(s.chain(2, 5), None);
        assert_eq!(s.find("b_end"), Some(3));
        assert!(s.is_end_site(3));
        assert_eq!(s.bones().count(), 4);
    }

    #[test]
    fn invalid_skeletons_are_errors() {
        let dup = Skeleton::new(vec![
            JointDef::new("x", None, Vec3::ZERO),
            JointDef::new("x", Some(0), Vec3::X),
        ]);
        assert!(matches!(
            dup,
            Err(SkeletonError::DuplicateName {
                first: 0,
                second: 1,
                ..
            })
        ));
        let order = Skeleton::new(vec![JointDef::new("x", Some(0), Vec3::ZERO)]);
        assert!(matches!(order, Err(SkeletonError::ParentOrder { .. })));
        let leaf = Skeleton::new(vec![
            JointDef::new("x", None, Vec3::ZERO),
            JointDef::end_site("e", 0, Vec3::X),
            JointDef::new("y", Some(1), Vec3::X),
        ]);
        assert!(matches!(leaf, Err(SkeletonError::ChildOfEndSite { .. })));
        let nan = Skeleton::new(vec![JointDef::new("x", None, Vec3::NAN)]);
        assert!(matches!(nan, Err(SkeletonError::NotFinite { .. })));
    }
}
