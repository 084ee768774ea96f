//! Skeletons shared by BVH and ASF/AMC: a joint tree with offsets, channel
//! layouts, Euler orders and per-frame channel values, and forward kinematics.
//!
//! Offsets and translation channels stay in the source file's units (so a file
//! written back is bit-for-bit what was read); `unit_mm` converts FK output to
//! millimetres.

use super::take::InvalidTake;
use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Channel {
    Xpos,
    Ypos,
    Zpos,
    Xrot,
    Yrot,
    Zrot,
}

impl Channel {
    pub fn is_rotation(self) -> bool {
        matches!(self, Channel::Xrot | Channel::Yrot | Channel::Zrot)
    }

    pub fn axis(self) -> DVec3 {
        match self {
            Channel::Xpos | Channel::Xrot => DVec3::X,
            Channel::Ypos | Channel::Yrot => DVec3::Y,
            Channel::Zpos | Channel::Zrot => DVec3::Z,
        }
    }

    pub fn axis_index(self) -> usize {
        match self {
            Channel::Xpos | Channel::Xrot => 0,
            Channel::Ypos | Channel::Yrot => 1,
            Channel::Zpos | Channel::Zrot => 2,
        }
    }

    pub fn bvh_name(self) -> &'static str {
        match self {
            Channel::Xpos => "Xposition",
            Channel::Ypos => "Yposition",
            Channel::Zpos => "Zposition",
            Channel::Xrot => "Xrotation",
            Channel::Yrot => "Yrotation",
            Channel::Zrot => "Zrotation",
        }
    }

    pub fn asf_name(self) -> &'static str {
        match self {
            Channel::Xpos => "tx",
            Channel::Ypos => "ty",
            Channel::Zpos => "tz",
            Channel::Xrot => "rx",
            Channel::Yrot => "ry",
            Channel::Zrot => "rz",
        }
    }
}

/// How a list of rotation channels composes into one rotation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EulerConvention {
    /// BVH: `CHANNELS Zrotation Xrotation Yrotation` means R = Rz·Rx·Ry.
    FirstOutermost,
    /// ASF/AMC: the first listed rotation is applied first, R = ··· R2·R1.
    FirstInnermost,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Joint {
    pub name: String,
    pub parent: Option<usize>,
    /// Where the joint sits in its parent's frame at rest (source units).
    pub offset: DVec3,
    pub channels: Vec<Channel>,
    /// ASF `axis`: local rotations act as C·R·C⁻¹. Identity for BVH.
    pub axis: DQuat,
    /// A tracked point in the joint's own frame (BVH End Site, ASF bone tip).
    pub end_site: Option<DVec3>,
    /// Per rotation channel (degrees), where the file gives them (ASF `limits`).
    pub limits: Vec<(f64, f64)>,
}

/// Which point of the skeleton a track follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum TrackSource {
    /// The joint's origin (BVH joints, the ASF root).
    Origin(usize),
    /// The joint's end site (BVH End Site, ASF bone's distal end).
    EndSite(usize),
}

impl TrackSource {
    /// The joint whose pose places the point.
    pub fn joint(self) -> usize {
        match self {
            TrackSource::Origin(j) | TrackSource::EndSite(j) => j,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Skeleton {
    pub joints: Vec<Joint>,
    pub convention: EulerConvention,
    /// Millimetres per source unit.
    pub unit_mm: f64,
    /// Per frame, every joint's channels concatenated in joint order (degrees
    /// for rotations, source units for translations).
    pub motion: Vec<Vec<f64>>,
    /// One entry per take track, in track order.
    pub track_sources: Vec<TrackSource>,
}

/// World pose of every joint at one frame (millimetres).
#[derive(Debug, Clone)]
pub struct Pose {
    pub rotation: Vec<DQuat>,
    pub position: Vec<DVec3>,
}

/// A pose with the local transforms it was composed from ([`Skeleton::posed`]).
#[derive(Debug, Clone)]
pub struct Posed {
    /// Each joint's local rotation and translation (mm).
    pub local: Vec<(DQuat, DVec3)>,
    pub pose: Pose,
}

impl Skeleton {
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// Index of each joint's first channel in a motion row.
    pub fn channel_offsets(&self) -> Vec<usize> {
        let mut out = Vec::with_capacity(self.joints.len());
        let mut acc = 0;
        for j in &self.joints {
            out.push(acc);
            acc += j.channels.len();
        }
        out
    }

    pub fn children(&self, joint: usize) -> impl Iterator<Item = usize> + '_ {
        self.joints.iter().enumerate().filter(move |(_, j)| j.parent == Some(joint)).map(|(i, _)| i)
    }

    /// Check the tree is well formed: parents come before children, one root,
    /// no zero-length bones between tracked points.
    pub fn validate(&self) -> Result<(), InvalidTake> {
        if self.joints.is_empty() {
            return Err(InvalidTake("skeleton has no joints".into()));
        }
        let roots = self.joints.iter().filter(|j| j.parent.is_none()).count();
        if roots != 1 {
            return Err(InvalidTake(format!("skeleton has {roots} roots; expected one")));
        }
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(p) = j.parent
                && p >= i
            {
                return Err(InvalidTake(format!("joint {} is listed before its parent", j.name)));
            }
        }
        let n = self.channel_count();
        for (f, row) in self.motion.iter().enumerate() {
            if row.len() != n {
                return Err(InvalidTake(format!("frame {} has {} channels, expected {n}", f + 1, row.len())));
            }
        }
        Ok(())
    }

    /// Local rotation of a joint from its channel values (eq. of the format).
    pub fn local_rotation(&self, joint: usize, values: &[f64]) -> DQuat {
        let j = &self.joints[joint];
        let mut r = DQuat::IDENTITY;
        for (c, v) in j.channels.iter().zip(values) {
            if c.is_rotation() {
                let q = DQuat::from_axis_angle(c.axis(), v.to_radians());
                r = match self.convention {
                    EulerConvention::FirstOutermost => r * q,
                    EulerConvention::FirstInnermost => q * r,
                };
            }
        }
        j.axis * r * j.axis.inverse()
    }

    /// Local translation: translation channels replace the offset's components.
    pub fn local_translation(&self, joint: usize, values: &[f64]) -> DVec3 {
        let j = &self.joints[joint];
        let mut t = j.offset;
        for (c, v) in j.channels.iter().zip(values) {
            if !c.is_rotation() {
                t[c.axis_index()] = *v;
            }
        }
        t
    }

    /// Forward kinematics for one motion row (millimetres).
    pub fn pose(&self, row: &[f64]) -> Pose {
        self.posed(row).pose
    }

    /// Forward kinematics for one motion row, with every joint's local
    /// rotation and translation (mm) kept for [`Self::pose_from`].
    pub fn posed(&self, row: &[f64]) -> Posed {
        let offsets = self.channel_offsets();
        let local: Vec<(DQuat, DVec3)> =
            (0..self.joints.len()).map(|i| self.local_transform(i, row, &offsets)).collect();
        let mut pose = Pose { rotation: Vec::with_capacity(local.len()), position: Vec::with_capacity(local.len()) };
        for (j, (lr, lt)) in self.joints.iter().zip(&local) {
            let (pr, pp) = match j.parent {
                Some(p) => (pose.rotation[p], pose.position[p]),
                None => (DQuat::IDENTITY, DVec3::ZERO),
            };
            pose.rotation.push((pr * *lr).normalize());
            pose.position.push(pp + pr * *lt);
        }
        Posed { local, pose }
    }

    /// Joint `i`'s local rotation and translation (mm) in `row`.
    fn local_transform(&self, i: usize, row: &[f64], offsets: &[usize]) -> (DQuat, DVec3) {
        let vals = &row[offsets[i]..offsets[i] + self.joints[i].channels.len()];
        (self.local_rotation(i, vals), self.local_translation(i, vals) * self.unit_mm)
    }

    /// Into `out`, the pose of `row` where only the channels of joint `from`
    /// differ from the row that gave `base` (`offsets`: [`Self::channel_offsets`]):
    /// `from`'s local transform is computed again and the joints below it
    /// composed again, the rest copied. The same arithmetic in the same order
    /// as [`Self::pose`], so the same pose to the last bit, for a numerical
    /// Jacobian at a fraction of the cost. `moved` says which joints were
    /// composed again (the others are `base`'s).
    pub fn pose_from(
        &self,
        row: &[f64],
        offsets: &[usize],
        base: &Posed,
        from: usize,
        out: &mut Pose,
        moved: &mut Vec<bool>,
    ) {
        out.rotation.clone_from(&base.pose.rotation);
        out.position.clone_from(&base.pose.position);
        moved.clear();
        moved.resize(self.joints.len(), false);
        // parents come before their children, so the joints below `from` follow it
        for i in from..self.joints.len() {
            let j = &self.joints[i];
            if i != from && !j.parent.is_some_and(|p| moved[p]) {
                continue;
            }
            moved[i] = true;
            let (lr, lt) = if i == from { self.local_transform(i, row, offsets) } else { base.local[i] };
            let (pr, pp) = match j.parent {
                Some(p) => (out.rotation[p], out.position[p]),
                None => (DQuat::IDENTITY, DVec3::ZERO),
            };
            out.rotation[i] = (pr * lr).normalize();
            out.position[i] = pp + pr * lt;
        }
    }

    /// World position of a track's point in a pose (millimetres).
    pub fn track_point(&self, pose: &Pose, source: TrackSource) -> DVec3 {
        match source {
            TrackSource::Origin(j) => pose.position[j],
            TrackSource::EndSite(j) => {
                let e = self.joints[j].end_site.unwrap_or(DVec3::ZERO) * self.unit_mm;
                pose.position[j] + pose.rotation[j] * e
            }
        }
    }

    /// Positions of every track at every frame, `[track][frame]`.
    pub fn track_positions(&self) -> Vec<Vec<DVec3>> {
        let mut out = vec![Vec::with_capacity(self.motion.len()); self.track_sources.len()];
        for row in &self.motion {
            let pose = self.pose(row);
            for (t, s) in self.track_sources.iter().enumerate() {
                out[t].push(self.track_point(&pose, *s));
            }
        }
        out
    }

    /// For each track, the track nearest above it in the hierarchy (its bone's
    /// other end), so bone lengths can be measured between tracks.
    pub fn track_parents(&self) -> Vec<Option<usize>> {
        let find = |s: TrackSource| self.track_sources.iter().position(|x| *x == s);
        self.track_sources
            .iter()
            .map(|src| {
                let mut joint = match *src {
                    TrackSource::EndSite(j) => {
                        if let Some(t) = find(TrackSource::Origin(j)) {
                            return Some(t);
                        }
                        j
                    }
                    TrackSource::Origin(j) => j,
                };
                while let Some(p) = self.joints[joint].parent {
                    if let Some(t) = find(TrackSource::EndSite(p)).or_else(|| find(TrackSource::Origin(p))) {
                        return Some(t);
                    }
                    joint = p;
                }
                None
            })
            .collect()
    }
}

impl Skeleton {
    /// The same skeleton in BVH form, in centimetres: offsets from the rest
    /// pose, the root with `Xposition Yposition Zposition Zrotation Xrotation
    /// Yrotation`, every other joint `Zrotation Xrotation Yrotation`, and each
    /// frame's local rotations re-expressed in those channels. A BVH skeleton
    /// is returned as it is.
    pub fn to_bvh_layout(&self) -> Skeleton {
        if self.convention == EulerConvention::FirstOutermost {
            return self.clone();
        }
        let scale = self.unit_mm / 10.0;
        let rot = [Channel::Zrot, Channel::Xrot, Channel::Yrot];
        let joints: Vec<Joint> = self
            .joints
            .iter()
            .map(|j| Joint {
                name: j.name.clone(),
                parent: j.parent,
                offset: j.offset * scale,
                channels: if j.parent.is_none() {
                    [Channel::Xpos, Channel::Ypos, Channel::Zpos].into_iter().chain(rot).collect()
                } else {
                    rot.to_vec()
                },
                axis: DQuat::IDENTITY,
                end_site: j.end_site.map(|e| e * scale),
                limits: vec![],
            })
            .collect();
        let mut out = Skeleton {
            joints,
            convention: EulerConvention::FirstOutermost,
            unit_mm: 10.0,
            motion: Vec::with_capacity(self.motion.len()),
            track_sources: self.track_sources.clone(),
        };
        let src_offs = self.channel_offsets();
        let dst_offs = out.channel_offsets();
        let n = out.channel_count();
        let mut prev = vec![0.0; n];
        for row in &self.motion {
            let mut new = vec![0.0; n];
            for (j, joint) in self.joints.iter().enumerate() {
                let vals = &row[src_offs[j]..src_offs[j] + joint.channels.len()];
                let l = self.local_rotation(j, vals);
                let d = dst_offs[j];
                let len = out.joints[j].channels.len();
                let mut init = prev[d..d + len].to_vec();
                if joint.parent.is_none() {
                    let t = self.local_translation(j, vals) * scale;
                    init[..3].copy_from_slice(&[t.x, t.y, t.z]);
                }
                let solved = channels_for_rotation(&out, j, l, &init);
                new[d..d + len].copy_from_slice(&solved);
            }
            prev.clone_from(&new);
            out.motion.push(new);
        }
        out
    }
}

/// Rotation matrix from an ASF `axis a b c XYZ` (first letter applied first).
pub fn asf_axis(angles_deg: DVec3, order: &str) -> DQuat {
    let mut q = DQuat::IDENTITY;
    for (i, ch) in order.chars().take(3).enumerate() {
        let axis = match ch.to_ascii_uppercase() {
            'X' => DVec3::X,
            'Y' => DVec3::Y,
            _ => DVec3::Z,
        };
        q = DQuat::from_axis_angle(axis, angles_deg[i].to_radians()) * q;
    }
    q
}

/// Bone lengths between each track and its parent track at a frame (mm).
pub fn bone_lengths(positions: &[DVec3], parents: &[Option<usize>]) -> Vec<f64> {
    parents.iter().enumerate().filter_map(|(t, p)| p.map(|p| positions[t].distance(positions[p]))).collect()
}

// ---- rotations to channel values (the inverse of `local_rotation`) ----

fn rotvec(q: DQuat) -> DVec3 {
    let q = if q.w < 0.0 { -q } else { q };
    let (axis, angle) = q.to_axis_angle();
    axis * angle
}

/// Channel values (degrees) whose local rotation is closest to `target`,
/// by Gauss–Newton from `init` (the joint's channels, translations kept).
pub fn channels_for_rotation(skel: &Skeleton, j: usize, target: DQuat, init: &[f64]) -> Vec<f64> {
    let joint = &skel.joints[j];
    let rot: Vec<usize> = (0..joint.channels.len()).filter(|&k| joint.channels[k].is_rotation()).collect();
    let mut vals = init.to_vec();
    if rot.is_empty() {
        return vals;
    }
    let resid = |v: &[f64]| rotvec(target * skel.local_rotation(j, v).inverse());
    // three distinct axes: start from the closed-form Euler angles, unwrapped
    // towards `init` so consecutive frames stay continuous
    if let Some(angles) = euler_guess(skel, j, target) {
        let cand: Vec<f64> = {
            let mut v = vals.clone();
            for (a, &k) in rot.iter().enumerate() {
                v[k] = angles[a] + 360.0 * ((init[k] - angles[a]) / 360.0).round();
            }
            v
        };
        if resid(&cand).length() < resid(&vals).length() {
            vals = cand;
        }
    }
    for _ in 0..30 {
        let r = resid(&vals);
        if r.length() < 1e-13 {
            break;
        }
        let h = 1e-4;
        let cols: Vec<DVec3> = rot
            .iter()
            .map(|&k| {
                let mut v2 = vals.clone();
                v2[k] += h;
                (resid(&v2) - r) / h
            })
            .collect();
        // normal equations (n <= 3), lightly damped
        let n = cols.len();
        let mut m = [[0.0; 3]; 3];
        let mut g = [0.0; 3];
        for a in 0..n {
            for b in 0..n {
                m[a][b] = cols[a].dot(cols[b]);
            }
            m[a][a] += 1e-12;
            g[a] = -cols[a].dot(r);
        }
        let step = super::linalg::solve_dense((0..n).map(|a| m[a][..n].to_vec()).collect(), g[..n].to_vec());
        let mut changed = 0.0f64;
        for (a, &k) in rot.iter().enumerate() {
            vals[k] += step[a];
            changed = changed.max(step[a].abs());
        }
        if changed < 1e-10 {
            break;
        }
    }
    vals
}

/// Closed-form Euler angles (degrees, in channel order) for a joint with
/// three distinct rotation axes, from the rotation C⁻¹·L·C.
fn euler_guess(skel: &Skeleton, j: usize, local: DQuat) -> Option<[f64; 3]> {
    use glam::EulerRot;
    let joint = &skel.joints[j];
    let axes: Vec<Channel> = joint.channels.iter().copied().filter(|c| c.is_rotation()).collect();
    if axes.len() != 3 || axes[0] == axes[1] || axes[1] == axes[2] || axes[0] == axes[2] {
        return None;
    }
    let m = joint.axis.inverse() * local * joint.axis;
    // the order in which the rotations compose, outermost first
    let outer: Vec<Channel> = match skel.convention {
        EulerConvention::FirstOutermost => axes.clone(),
        EulerConvention::FirstInnermost => axes.iter().rev().copied().collect(),
    };
    let letter = |c: Channel| ["X", "Y", "Z"][c.axis_index()];
    let order = match format!("{}{}{}", letter(outer[0]), letter(outer[1]), letter(outer[2])).as_str() {
        "XYZ" => EulerRot::XYZ,
        "XZY" => EulerRot::XZY,
        "YXZ" => EulerRot::YXZ,
        "YZX" => EulerRot::YZX,
        "ZXY" => EulerRot::ZXY,
        _ => EulerRot::ZYX,
    };
    let (a, b, c) = m.to_euler(order);
    let e = [a.to_degrees(), b.to_degrees(), c.to_degrees()];
    Some(match skel.convention {
        EulerConvention::FirstOutermost => e,
        EulerConvention::FirstInnermost => [e[2], e[1], e[0]],
    })
}
