//! From markers to a skeleton: calibrate a marker-set template on a take
//! (or a static trial), find the joint centres frame by frame, and solve a
//! skeleton's rotations through them, so a marker take exports as BVH.
//!
//! 0. **Samples set aside.** A sample that disagrees with the other markers
//!    of its segment by more than [`SOLVE_REJECT_MM`] (a ghost, a swapped
//!    label) is treated as not seen ([`SolveOptions::reject`]).
//! 1. **Segment poses.** Each segment's points (its markers, and the joint
//!    centre above it where it has fewer than three) get coordinates in the
//!    segment's own frame from the calibration frames (the first frame where
//!    all are seen fixes the frame; the others refine the average). In any
//!    frame with three of them seen, the segment's pose is their
//!    least-squares rigid fit (Horn's quaternion method). In a frame with
//!    two seen, the joint centre above it (placed by the segment above) is
//!    a third, where the three are not nearly in a line
//!    (docs/solve_proximal_notes.md). In a frame still unposed, the joint
//!    centres below it (a pelvis's hips, at the point each thigh turns
//!    about, placed by the thigh's own markers) are points too
//!    (docs/solve_distal_notes.md). The calibration and the report's
//!    all-segments frames use only the poses from the segment's own points.
//! 2. **Joint centres** by the template's rules ([`super::markers::Rule`]) on
//!    the calibration frames, kept in their segment's frame; in every frame
//!    a centre is its segment's pose applied to that, or the rule itself
//!    where the pose is unknown. A frame where neither works is a gap of the
//!    skeleton take, not a guess.
//! 3. **The skeleton**: one joint per template node at its centre, and each
//!    segment's markers as fixed points of the joint that moves it. Each
//!    segment is one rigid body: its joint, its children's joints and its
//!    markers are placed by their mean in the segment's frame, posed in a
//!    rest frame near the middle of the take. Rotations are solved by the IK
//!    ([`super::ik`]): per joint, least squares over the centre below and
//!    the markers seen, then Levenberg–Marquardt over the chain, so the
//!    markers pin the twist that centres alone cannot. The chain fits the
//!    markers by their distances to the fourth power ([`SolveOptions::power`]),
//!    which keeps its worst marker nearer (docs/solve_power_notes.md).
//!
//! The skeleton take is Y-up (BVH's convention): a Z-up capture (C3D, TRC)
//! is turned by -90° about X.

use super::ik::sync_skeleton_with;
use super::markers::{self, Fit, Rule, Template, TemplateError};
use super::skeleton::{Channel, EulerConvention, Joint, Pose, Skeleton, TrackSource};
use super::{Format, LengthUnit, Provenance, Take, Track, TrackKind};
use glam::{DQuat, DVec3};
use std::collections::HashMap;

/// The least-squares rigid motion taking `local` to `world` (Horn 1987):
/// world ≈ q · local + t.
pub fn rigid_fit(local: &[DVec3], world: &[DVec3]) -> (DQuat, DVec3) {
    let n = local.len().max(1) as f64;
    let (cl, cw) = (local.iter().sum::<DVec3>() / n, world.iter().sum::<DVec3>() / n);
    let mut s = [[0.0f64; 3]; 3];
    for (a, b) in local.iter().zip(world) {
        let (a, b) = (*a - cl, *b - cw);
        for i in 0..3 {
            for k in 0..3 {
                s[i][k] += a[i] * b[k];
            }
        }
    }
    let q = super::linalg::horn_rotation(&s);
    (q, cw - q * cl)
}

/// The power of the markers' distances the solve's IK minimises by default
/// (docs/solve_power_notes.md).
pub const SOLVE_POWER: f64 = 4.0;

/// The distance [`SolveOptions::reject`] sets samples aside beyond by
/// default (mm): 1.5 × the 20 mm target for the largest residual,
/// adopted by its rule (docs/solve_reject_notes.md).
pub const SOLVE_REJECT_MM: Option<f64> = Some(30.0);

/// Options of a solve.
#[derive(Debug, Clone)]
pub struct SolveOptions {
    /// A template by name; None: detect it from the labels.
    pub template: Option<String>,
    /// A static trial to calibrate on; None: the take's own frames.
    pub static_trial: Option<Take>,
    /// Measure each marker's offset again in the skeleton's solved frames and
    /// run the IK once more with them (an option: docs/solve_refit_notes.md).
    pub refit: bool,
    /// The IK fits the markers by the sum of their distances to this power: 2
    /// is least squares, more weighs the worst markers more (docs/solve_power_notes.md).
    pub power: f64,
    /// Samples of a segment's markers that disagree with the others by more
    /// than this (mm) are set aside (a ghost or a swapped label) and treated
    /// as not seen: the rule is `Markers::set_aside_inconsistent`'s. None:
    /// every sample is used.
    pub reject: Option<f64>,
}

/// A distance for [`SolveOptions::reject`], from text: mm, more than 0, or `none`.
pub fn parse_reject(text: &str) -> Result<Option<f64>, String> {
    match text.trim() {
        "none" => Ok(None),
        t => match t.parse::<f64>() {
            Ok(mm) if mm.is_finite() && mm > 0.0 => Ok(Some(mm)),
            _ => Err("a distance in mm, more than 0, or none".into()),
        },
    }
}

/// A power for [`SolveOptions::power`], from text: a number, 2 or more.
pub fn parse_power(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(p) if p.is_finite() && (super::ik::LEAST_SQUARES..=16.0).contains(&p) => Ok(p),
        _ => Err("a number from 2 (least squares) to 16".into()),
    }
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions { template: None, static_trial: None, refit: false, power: SOLVE_POWER, reject: SOLVE_REJECT_MM }
    }
}

/// Residuals of markers, mm.
#[derive(Debug, Clone, Default)]
pub struct Residual {
    pub sum_sq: f64,
    pub max: f64,
    pub count: usize,
}

impl Residual {
    fn push(&mut self, d: f64) {
        self.sum_sq += d * d;
        self.max = self.max.max(d);
        self.count += 1;
    }
    pub fn rms(&self) -> f64 {
        if self.count == 0 { f64::NAN } else { (self.sum_sq / self.count as f64).sqrt() }
    }
}

/// What a solve did and how well.
#[derive(Debug, Clone)]
pub struct SolveReport {
    pub template: String,
    pub fit: Fit,
    /// Frames the calibration used, and where they came from.
    pub calibration_frames: usize,
    pub calibrated_on: String,
    /// Bone lengths (mm, median over the frames both ends are found), by track.
    pub bones: Vec<(String, f64)>,
    /// Per marker: its residual in the calibration frames (segment-pose fit).
    pub calibration_residuals: Vec<(String, Residual)>,
    /// Per marker: FK of the solved skeleton against the marker, every frame it is seen.
    pub residuals: Vec<(String, Residual)>,
    pub overall: Residual,
    /// The same, in frames where every segment has three of its points seen.
    pub overall_full: Residual,
    /// The same samples against their own segment's rigid fit, no joints: how far the
    /// markers themselves are from moving rigidly with their clusters (skin, a loose
    /// marker). A skeleton of rigid segments cannot reach much below it.
    pub rigid_full: Residual,
    /// Segments never solvable (fewer than three points in every frame).
    pub unsolvable: Vec<String>,
    /// Frames where each output track could not be found (gaps of the skeleton take).
    pub gaps: usize,
    /// The distance [`SolveOptions::reject`] set samples aside beyond, and per
    /// marker how many it set aside (markers with none left out).
    pub set_aside: Option<(f64, Vec<(String, usize)>)>,
}

impl std::fmt::Display for SolveReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "marker set: {} ({})", self.template, self.calibrated_on)?;
        if !self.fit.read_as.is_empty() {
            writeln!(f, "  labels read by the template's names: {}", self.fit.read_as.join(", "))?;
        }
        if !self.fit.unused.is_empty() {
            writeln!(f, "  markers the template does not use: {}", self.fit.unused.join(", "))?;
        }
        if !self.unsolvable.is_empty() {
            writeln!(
                f,
                "  segments that cannot be solved (fewer than 3 points in every frame): {}",
                self.unsolvable.join(", ")
            )?;
        }
        writeln!(f, "  calibration: {} frames; bone lengths (mm):", self.calibration_frames)?;
        for (b, l) in &self.bones {
            writeln!(f, "    {b:<12} {l:7.1}")?;
        }
        writeln!(f, "  marker residuals (mm): calibration RMS / solve RMS / solve max")?;
        // a residual with no samples (a segment never posed from its own markers) is a dash, not NaN
        let cell = |v: f64, count: usize| (count > 0 && v.is_finite()).then(|| format!("{v:6.1}"));
        let mut dashes = false;
        for ((m, c), (_, r)) in self.calibration_residuals.iter().zip(&self.residuals) {
            let cells = [cell(c.rms(), c.count), cell(r.rms(), r.count), cell(r.max, r.count)];
            dashes |= cells.iter().any(Option::is_none);
            let [a, b, d] = cells.map(|x| x.unwrap_or_else(|| "     -".into()));
            writeln!(f, "    {m:<12} {a} / {b} / {d}")?;
        }
        if dashes {
            writeln!(
                f,
                "    (-: no samples, or none usable: the marker was never seen where its segment could be posed)"
            )?;
        }
        write!(f, "  {}", self.overall_line())?;
        write!(
            f,
            "\n  the same samples against each segment's own rigid fit (no joints): {}",
            rms_max(&self.rigid_full)
        )?;
        if let Some(line) = self.set_aside_line() {
            write!(f, "\n  {line}")?;
        }
        Ok(())
    }
}

fn rms_max(r: &Residual) -> String {
    if r.count > 0 { format!("RMS {:.1}, max {:.1} mm", r.rms(), r.max) } else { "no samples".to_string() }
}

impl SolveReport {
    /// The solve's residuals in one line: over every solved frame, and in the
    /// frames where every segment is solvable.
    pub fn overall_line(&self) -> String {
        format!(
            "overall: {} ({} marker samples); in frames with every segment solvable: {}",
            rms_max(&self.overall),
            self.overall.count,
            rms_max(&self.overall_full)
        )
    }

    /// What the solve set aside, in one line (None where it set nothing
    /// aside because `reject` was off).
    pub fn set_aside_line(&self) -> Option<String> {
        let (mm, markers) = self.set_aside.as_ref()?;
        if markers.is_empty() {
            return Some(format!("set aside as inconsistent with their segment (over {mm} mm): none"));
        }
        let total: usize = markers.iter().map(|(_, k)| k).sum();
        let each: Vec<String> = markers.iter().map(|(m, k)| format!("{m} {k}")).collect();
        Some(format!(
            "set aside in the take where a segment's markers did not fit rigidly within {mm} mm, each more than \
             that from where the segment's other markers put it (a ghost or a swapped label; not used, not \
             scored): {total} samples ({})",
            each.join(", ")
        ))
    }
}

/// A marker take solved: the skeleton take and the report.
pub struct Solved {
    /// Joint-centre tracks (the template's track names) and the markers, with
    /// the skeleton; Y-up, mm.
    pub take: Take,
    /// Where each template point is, per frame (lab coordinates, mm).
    pub points: HashMap<String, Vec<Option<DVec3>>>,
    /// Where each marker should be (by the take's bare label, lab coordinates): its
    /// segment's pose applied to its calibrated place, where three of the
    /// segment's other points are seen, else the solved skeleton's, where its
    /// joint is solved. The kinematic fill.
    pub markers: HashMap<String, Vec<Option<DVec3>>>,
    /// Per marker, the frames where its place in `markers` is the solved
    /// skeleton's and neither it nor another marker of its segment is seen:
    /// nothing there measures how the segment turns about its joint centres
    /// (`kinematic:pinned` leaves them out; docs/solve_pinned_notes.md).
    pub unmeasured: HashMap<String, Vec<bool>>,
    /// Per marker (by the take's bare label, as `markers`), the frames whose
    /// sample the solve set aside as inconsistent with its segment
    /// ([`SolveOptions::reject`]).
    pub set_aside: HashMap<String, Vec<bool>>,
    pub report: SolveReport,
}

impl Solved {
    /// `take` as the solve saw it: the samples it set aside marked missing
    /// (every track of their label); None where it set none aside.
    pub fn without_set_aside(&self, take: &Take) -> Option<Take> {
        if self.set_aside.is_empty() {
            return None;
        }
        let mut seen = take.clone();
        for t in &mut seen.tracks {
            if let Some(aside) = self.set_aside.get(&markers::bare(&t.name)) {
                t.valid.iter_mut().zip(aside).for_each(|(v, a)| *v &= !a);
            }
        }
        Some(seen)
    }

    /// [`Solved::markers`] without the frames in [`Solved::unmeasured`]: each
    /// marker's place only where its segment's turn is measured.
    pub fn measured_markers(&self) -> HashMap<String, Vec<Option<DVec3>>> {
        self.markers
            .iter()
            .map(|(name, at)| {
                let unmeasured = |f: usize| self.unmeasured.get(name).is_some_and(|u| u[f]);
                (name.clone(), at.iter().enumerate().map(|(f, p)| p.filter(|_| !unmeasured(f))).collect())
            })
            .collect()
    }
}

/// Turn lab coordinates into the skeleton's Y-up ones.
fn to_y_up(p: DVec3, up: usize) -> DVec3 {
    if up == 2 { DVec3::new(p.x, p.z, -p.y) } else { p }
}

/// Back from the skeleton's Y-up coordinates to the lab's.
pub fn from_y_up(p: DVec3, up: usize) -> DVec3 {
    if up == 2 { DVec3::new(p.x, -p.z, p.y) } else { p }
}

/// Marker positions by the template's names ([`Template::marker_of`]): the
/// track with the most samples where a name repeats.
struct Markers<'a> {
    take: &'a Take,
    index: HashMap<String, usize>,
    /// Every bare label of the take read as each template marker (`LFWT`
    /// and `LASI` both for `LASI`, where a take has both).
    labels: HashMap<String, Vec<String>>,
    /// Per template marker, the frames whose sample is set aside
    /// ([`Markers::set_aside_inconsistent`]).
    set_aside: HashMap<String, Vec<bool>>,
}

impl<'a> Markers<'a> {
    /// The take's markers by the template's names, with the samples that
    /// disagree with their segment set aside where `reject` is given.
    fn new(take: &'a Take, t: &Template, reject: Option<f64>) -> Markers<'a> {
        let mut index: HashMap<String, usize> = HashMap::new();
        let mut labels: HashMap<String, Vec<String>> = HashMap::new();
        for (i, tr) in take.tracks.iter().enumerate().filter(|(_, tr)| tr.kind.is_marker()) {
            let seen = tr.valid.iter().filter(|v| **v).count();
            let name = t.marker_of(&tr.name);
            let bare = markers::bare(&tr.name);
            let of = labels.entry(name.clone()).or_default();
            if !of.contains(&bare) {
                of.push(bare);
            }
            let e = index.entry(name).or_insert(i);
            if take.tracks[*e].valid.iter().filter(|v| **v).count() < seen {
                *e = i;
            }
        }
        let mut m = Markers { take, index, labels, set_aside: HashMap::new() };
        if let Some(mm) = reject {
            m.set_aside_inconsistent(t, mm);
        }
        m
    }
    /// In each segment with four or more markers: fit their places in the
    /// segment's frame, then in every frame, while the worst marker seen is
    /// more than `limit` mm from its place, set aside the marker whose
    /// leaving-out lets the others fit closest and which is more than `limit`
    /// from where they put it, keeping three. Then fit the places again
    /// without those samples and decide afresh from every sample (where no
    /// frame is left with all of them, the first decision stands). Each
    /// segment decides from its own fit alone; a marker two segments share
    /// is set aside where either sets it aside (docs/solve_reject_notes.md).
    fn set_aside_inconsistent(&mut self, t: &Template, limit: f64) {
        let n = self.take.frames();
        let every: Vec<usize> = (0..n).collect();
        let mut all: HashMap<String, Vec<bool>> = HashMap::new();
        for seg in &t.segments {
            let names: Vec<String> = seg.markers.iter().filter(|x| self.has(x)).cloned().collect();
            if names.len() < 4 {
                continue;
            }
            // per frame, which markers of `names` (in its order, which the fit keeps) are set aside
            let mut aside: Vec<Vec<bool>> = vec![vec![false; names.len()]; n];
            for _ in 0..2 {
                // the places fitted without the samples set aside so far
                let world = |f: usize, nm: &str| {
                    let i = names.iter().position(|x| x == nm).expect("named");
                    self.seen_at(nm, f).filter(|_| !aside[f][i])
                };
                let fit = fit_segment(&names, n, &world, &every);
                if fit.pose_points.is_empty() {
                    break;
                }
                let mut decided = vec![vec![false; names.len()]; n];
                for (f, row) in decided.iter_mut().enumerate() {
                    // (index in `names`, place in the segment's frame, where seen)
                    let mut seen: Vec<(usize, DVec3, DVec3)> = fit
                        .pose_points
                        .iter()
                        .enumerate()
                        .filter_map(|(i, (nm, l))| Some((i, *l, self.seen_at(nm, f)?)))
                        .collect();
                    while let Some(k) = inconsistent(&seen, limit) {
                        row[seen[k].0] = true;
                        seen.remove(k);
                    }
                }
                aside = decided;
            }
            for (i, nm) in names.iter().enumerate().filter(|(i, _)| aside.iter().any(|row| row[*i])) {
                let e = all.entry(nm.clone()).or_insert_with(|| vec![false; n]);
                e.iter_mut().zip(&aside).for_each(|(a, row)| *a |= row[i]);
            }
        }
        self.set_aside = all;
    }
    /// How many samples of each marker are set aside (markers with some).
    fn set_aside_counts(&self) -> Vec<(String, usize)> {
        let mut v: Vec<(String, usize)> =
            self.set_aside.iter().map(|(m, f)| (m.clone(), f.iter().filter(|x| **x).count())).collect();
        v.sort();
        v
    }
    /// The take's own bare labels for a template marker (`LFWT` for `LASI`;
    /// the marker's name where the take has none).
    fn labels_of(&self, name: &str) -> Vec<String> {
        self.labels.get(name).cloned().unwrap_or_else(|| vec![name.to_string()])
    }
    /// The marker in frame `f`, where it is seen and not set aside.
    fn at(&self, name: &str, f: usize) -> Option<DVec3> {
        if self.set_aside.get(name).is_some_and(|v| v[f]) {
            return None;
        }
        self.seen_at(name, f)
    }
    /// The marker in frame `f`, where it is seen, set aside or not.
    fn seen_at(&self, name: &str, f: usize) -> Option<DVec3> {
        let t = &self.take.tracks[*self.index.get(name)?];
        t.valid[f].then(|| t.positions[f])
    }
    fn has(&self, name: &str) -> bool {
        self.index.contains_key(name)
    }
}

/// Of markers seen in one frame (an index, place in the segment's frame,
/// where seen), four or more, whose rigid fit leaves one more than `limit` from its
/// place: the one to set aside, the marker whose leaving-out lets the others
/// (three not in a line) fit closest, of those more than `limit` from where
/// the others put it. None where all fit, fewer than four are seen, or no
/// one marker explains it.
fn inconsistent(seen: &[(usize, DVec3, DVec3)], limit: f64) -> Option<usize> {
    if seen.len() < 4 {
        return None;
    }
    let off = |pts: &[&(usize, DVec3, DVec3)], (q, t): (DQuat, DVec3)| {
        pts.iter().map(|(_, l, w)| (q * *l + t).distance(*w)).fold(0.0, f64::max)
    };
    let all: Vec<&(usize, DVec3, DVec3)> = seen.iter().collect();
    let fit = |pts: &[&(usize, DVec3, DVec3)]| {
        let (l, w): (Vec<DVec3>, Vec<DVec3>) = pts.iter().map(|(_, l, w)| (*l, *w)).unzip();
        rigid_fit(&l, &w)
    };
    if off(&all, fit(&all)) <= limit {
        return None;
    }
    (0..seen.len())
        .filter_map(|k| {
            let others: Vec<&(usize, DVec3, DVec3)> =
                seen.iter().enumerate().filter(|(i, _)| *i != k).map(|(_, x)| x).collect();
            let w: Vec<DVec3> = others.iter().map(|x| x.2).collect();
            if !poses_a_segment(&w) {
                return None;
            }
            let pose = fit(&others);
            let own = off(&[&seen[k]], pose);
            (own > limit).then(|| (k, off(&others, pose)))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k)
}

/// A subject measurement by name, case-insensitive (C3D upper-cases them).
fn subject(take: &Take, key: &str) -> Option<f64> {
    take.provenance.subject.iter().find(|(k, _)| k.eq_ignore_ascii_case(key)).map(|(_, v)| *v).filter(|v| *v > 0.0)
}

/// A rule's point in one frame, from markers (`m`) and earlier points (`p`).
fn by_rule(rule: &Rule, take: &Take, m: &Markers, f: usize, p: &HashMap<String, DVec3>) -> Option<DVec3> {
    let get = |n: &str| p.get(n).copied().or_else(|| m.at(n, f));
    match rule {
        Rule::Marker(n) => m.at(n, f),
        Rule::Mean(v) => {
            let pts: Option<Vec<DVec3>> = v.iter().map(|n| get(n)).collect();
            pts.map(|pts| pts.iter().sum::<DVec3>() / pts.len() as f64)
        }
        Rule::Harrington(h) => {
            let (la, ra) = (m.at(&h.lasi, f)?, m.at(&h.rasi, f)?);
            let ps: Vec<DVec3> = h.psis.iter().filter_map(|n| m.at(n, f)).collect();
            // both PSIS, or a sacral marker alone
            let back = match ps.len() {
                0 => return None,
                _ => ps.iter().sum::<DVec3>() / ps.len() as f64,
            };
            let mid = (la + ra) * 0.5;
            let z = (ra - la).normalize_or_zero(); // to the right
            let x0 = (mid - back).normalize_or_zero(); // forward
            let y = z.cross(x0).normalize_or_zero(); // up
            let x = y.cross(z);
            let (pw, pd) = (la.distance(ra), mid.distance(back));
            let side = if h.side == "right" { 1.0 } else { -1.0 };
            let local = match h.leg_length.as_deref().and_then(|k| subject(take, k)) {
                // Hara 2016, from the leg length (mm): anterior, superior, lateral
                Some(ll) => DVec3::new(11.0 - 0.063 * ll, -9.0 - 0.078 * ll, side * (8.0 + 0.086 * ll)),
                // Harrington 2007, in mm: posterior, inferior and lateral of the mid-ASIS
                None => DVec3::new(-0.24 * pd - 9.9, -0.30 * pw - 10.9, side * (0.33 * pw + 7.3)),
            };
            Some(mid + x * local.x + y * local.y + z * local.z)
        }
        Rule::Chord(c) => {
            let (prox, wand, mk) = (get(&c.proximal)?, get(&c.wand)?, m.at(&c.marker, f)?);
            let width = subject(take, &c.width).unwrap_or(c.default_width_mm);
            chord(wand, prox, mk, width / 2.0 + c.marker_radius_mm)
        }
        Rule::PigShoulder(r) => {
            let [c7, t10, clav, strn] = [0, 1, 2, 3].map(|i| m.at(&r.thorax[i], f));
            let (c7, t10, clav, strn, sho) = (c7?, t10?, clav?, strn?, m.at(&r.marker, f)?);
            // the thorax: z down the trunk, x forward square to it
            let z = ((strn + t10) - (clav + c7)).normalize_or_zero();
            let y = z.cross((clav + strn) - (c7 + t10)).normalize_or_zero();
            let x = y.cross(z).normalize_or_zero();
            let origin = clav - x * r.marker_radius_mm;
            // the wand, square to the thorax's forward axis and to the line to the marker
            let wand = origin + x.cross((sho - origin).normalize_or_zero()).normalize_or_zero() * side(&r.side);
            let offset = subject(take, &r.offset).unwrap_or(r.default_offset_mm);
            chord(wand, origin, sho, offset + r.marker_radius_mm)
        }
        Rule::PigElbow(r) => {
            let (sjc, elb) = (get(&r.proximal)?, m.at(r.marker.as_deref()?, f)?);
            let mid = (m.at(&r.wrist[0], f)? + m.at(&r.wrist[1], f)?) * 0.5;
            // the arm plane's normal; nearly straight, the plane (and so the centre) is not known
            let (a, b) = (sjc - elb, mid - elb);
            let normal = a.cross(b);
            if normal.length() < MIN_ARM_SINE * a.length() * b.length() {
                return None;
            }
            let width = subject(take, &r.width).unwrap_or(r.default_width_mm);
            chord(elb + normal.normalize() * side(&r.side), sjc, elb, width / 2.0 + r.marker_radius_mm)
        }
        Rule::PigWrist(r) => {
            let (wra, wrb, ejc) = (m.at(&r.wrist[0], f)?, m.at(&r.wrist[1], f)?, get(&r.proximal)?);
            let mid = (wra + wrb) * 0.5;
            let across = (ejc - mid).cross(wra - wrb).try_normalize()?;
            let width = subject(take, &r.width).unwrap_or(r.default_width_mm);
            Some(mid - across * side(&r.side) * (width / 2.0 + r.marker_radius_mm))
        }
        Rule::Score(_) => None,
    }
}

/// Plug-in Gait's chord function (pyCGM's `findJointC`): the point `d` from
/// the marker `mk`, square to the proximal centre `prox` (on the circle over
/// prox–marker), in the plane of the three with the wand, on the side away
/// from the wand. None when the marker is not more than `d` from `prox`, or
/// the wand lies on their line.
fn chord(wand: DVec3, prox: DVec3, mk: DVec3, d: f64) -> Option<DVec3> {
    let along = mk - prox;
    let l = along.length();
    if l <= d {
        return None;
    }
    let u = along / l;
    let w = wand - prox;
    // a wand on the line (or not known) gives no plane
    let v = -(w - u * w.dot(u)).try_normalize()?;
    let cos = d / l;
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    Some(mk + d * (-u * cos + v * sin))
}

/// +1 for the left side, −1 for the right: Plug-in Gait's arm constructions
/// mirror each other.
fn side(name: &str) -> f64 {
    if name == "right" { -1.0 } else { 1.0 }
}

/// The elbow's centre is left unknown in frames where the shoulder centre,
/// the elbow marker and the wrist bar are this nearly in a line (the sine of
/// the angle at the elbow marker: about 3°).
const MIN_ARM_SINE: f64 = 0.05;

/// A segment's calibrated points and the pose of each frame.
#[derive(Default)]
struct SegmentFit {
    /// Points the pose is fitted to, with their coordinates in the segment's frame.
    pose_points: Vec<(String, DVec3)>,
    /// Every point fixed in the segment (pose points, joint centres), local.
    local: HashMap<String, DVec3>,
    poses: Vec<Option<(DQuat, DVec3)>>,
    /// Frames whose pose needed the joint centre above the segment (fewer
    /// than three of its own points seen): [`pose_with_proximal`].
    by_joint: Vec<bool>,
}

impl SegmentFit {
    /// The pose of frame `f` from the segment's own points (three seen).
    fn marker_pose(&self, f: usize) -> Option<(DQuat, DVec3)> {
        self.poses[f].filter(|_| !self.by_joint.get(f).copied().unwrap_or(false))
    }
}

/// Whether three points are far enough from a line to fix a pose (mm): the
/// triangle's height over its longest side at least this.
const MIN_SPREAD_MM: f64 = 10.0;

/// Twice a triangle's area over its longest side: its height there, small
/// when any two corners nearly coincide or all three nearly line up.
fn spread(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let longest = a.distance(b).max(b.distance(c)).max(c.distance(a));
    (b - a).cross(c - a).length() / longest.max(1e-9)
}

/// Whether points fix a pose: at least three, three of them not nearly in a line.
fn poses_a_segment(w: &[DVec3]) -> bool {
    let k = w.len();
    (0..k).any(|a| (a + 1..k).any(|b| (b + 1..k).any(|c| spread(w[a], w[b], w[c]) >= MIN_SPREAD_MM)))
}

/// In frames where the segment is not posed, pose it from the points seen
/// and the joint centre above it (`proximal`, placed by the segment above),
/// where that makes three points not nearly in a line. The centre's place in
/// the segment's frame is its mean over the frames where both are known.
fn pose_with_proximal(sf: &mut SegmentFit, proximal: &str, world: &dyn Fn(usize, &str) -> Option<DVec3>) {
    if sf.pose_points.iter().any(|(n, _)| n == proximal) {
        return;
    }
    let n = sf.poses.len();
    let (sum, k) = (0..n)
        .filter_map(|f| Some((sf.poses[f]?, world(f, proximal)?)))
        .fold((DVec3::ZERO, 0usize), |(s, k), ((q, t), p)| (s + q.inverse() * (p - t), k + 1));
    if k == 0 {
        return;
    }
    let centre = sum / k as f64;
    sf.by_joint = vec![false; n];
    for f in 0..n {
        let Some(c) = world(f, proximal).filter(|_| sf.poses[f].is_none()) else { continue };
        let (mut l, mut w): (Vec<DVec3>, Vec<DVec3>) =
            sf.pose_points.iter().filter_map(|(nm, lp)| Some((*lp, world(f, nm)?))).unzip();
        l.push(centre);
        w.push(c);
        if poses_a_segment(&w) {
            sf.poses[f] = Some(rigid_fit(&l, &w));
            sf.by_joint[f] = true;
        }
    }
}

/// A segment's pose in each frame (None: not posed).
type Poses = Vec<Option<(DQuat, DVec3)>>;

/// In frames where the segment is still not posed, pose it from its points
/// seen and the joint centres below it (a pelvis's hip centres), each placed
/// by the segment it moves (the thigh) where that segment's own markers pose
/// it (three seen), where that makes three points not nearly in a line. A
/// centre is the point the two segments turn about over the take (SCoRE,
/// [`score`]), in each one's frame. The segment's points (its joint centres) are then posed
/// in those frames too, where nothing else found them.
fn pose_with_distal(
    sf: &mut SegmentFit,
    seg: &markers::Segment,
    t: &Template,
    m: &Markers,
    own_fits: &HashMap<&str, SegmentFit>,
    pts: &mut HashMap<String, Vec<Option<DVec3>>>,
) {
    let n = sf.poses.len();
    if !(0..n).any(|f| sf.poses[f].is_none()) {
        return;
    }
    // (the centre's place in this segment, its place in the segment below, that segment's poses):
    // the point the two turn about (SCoRE), not the template's rule, which need not be a point
    // fixed in the segment below (a regression's hip centre moves in the thigh as the hip turns)
    let own: Vec<_> = (0..n).map(|f| sf.marker_pose(f)).collect();
    let mut below: Vec<(DVec3, DVec3, &Poses)> = Vec::new();
    for child in &t.segments {
        let Some(centre) = &child.proximal else { continue };
        if !t.points.iter().any(|p| &p.name == centre && p.segment == seg.name) {
            continue;
        }
        // (a segment with fewer than three markers has no pose of its own: `score` finds nothing)
        let poses = &own_fits[child.name.as_str()].poses;
        if let Some((here, there)) = score(&own, poses) {
            below.push((here, there, poses));
        }
    }
    if below.is_empty() {
        return;
    }
    sf.by_joint.resize(n, false);
    let mut posed = Vec::new();
    let unposed: Vec<usize> = (0..n).filter(|&f| sf.poses[f].is_none()).collect();
    for f in unposed {
        let (mut l, mut w): (Vec<DVec3>, Vec<DVec3>) = sf
            .pose_points
            .iter()
            .filter_map(|(nm, lp)| Some((*lp, pts.get(nm).and_then(|v| v[f]).or_else(|| m.at(nm, f))?)))
            .unzip();
        for (here, there, poses) in &below {
            if let Some((q, tr)) = poses[f] {
                l.push(*here);
                w.push(q * *there + tr);
            }
        }
        if poses_a_segment(&w) {
            sf.poses[f] = Some(rigid_fit(&l, &w));
            sf.by_joint[f] = true;
            posed.push(f);
        }
    }
    for p in t.points.iter().filter(|p| p.segment == seg.name) {
        let (Some(&local), Some(track)) = (sf.local.get(&p.name), pts.get_mut(&p.name)) else { continue };
        for &f in &posed {
            if track[f].is_none() {
                let (q, tr) = sf.poses[f].expect("posed");
                track[f] = Some(q * local + tr);
            }
        }
    }
}

/// Fit the local coordinates of `names` over the frames where all are seen
/// (`world(f, name)`), then the pose of every frame with three seen.
fn fit_segment(
    names: &[String],
    frames: usize,
    world: &dyn Fn(usize, &str) -> Option<DVec3>,
    calib: &[usize],
) -> SegmentFit {
    let mut s = SegmentFit { poses: vec![None; frames], ..Default::default() };
    let full: Vec<usize> = calib.iter().copied().filter(|&f| names.iter().all(|n| world(f, n).is_some())).collect();
    let Some(&f0) = full.first() else { return s };
    let pts0: Vec<DVec3> = names.iter().map(|n| world(f0, n).expect("seen")).collect();
    let c0 = pts0.iter().sum::<DVec3>() / pts0.len() as f64;
    let mut local: Vec<DVec3> = pts0.iter().map(|p| *p - c0).collect();
    // refine: the mean of every full frame, brought back by its pose
    for _ in 0..2 {
        let mut acc = vec![DVec3::ZERO; names.len()];
        for &f in &full {
            let w: Vec<DVec3> = names.iter().map(|n| world(f, n).expect("seen")).collect();
            let (q, t) = rigid_fit(&local, &w);
            let qi = q.inverse();
            for (a, p) in acc.iter_mut().zip(&w) {
                *a += qi * (*p - t);
            }
        }
        local = acc.into_iter().map(|a| a / full.len() as f64).collect();
    }
    s.pose_points = names.iter().cloned().zip(local.iter().copied()).collect();
    s.local = s.pose_points.iter().cloned().collect();
    for f in 0..frames {
        let (l, w): (Vec<DVec3>, Vec<DVec3>) =
            s.pose_points.iter().filter_map(|(n, lp)| Some((*lp, world(f, n)?))).unzip();
        if l.len() >= 3 {
            s.poses[f] = Some(rigid_fit(&l, &w));
        }
    }
    s
}

/// SCoRE: the points c₁ (in segment 1) and c₂ (in segment 2) with
/// R₁c₁ + t₁ ≈ R₂c₂ + t₂ over the frames both poses are known (least squares).
fn score(a: &[Option<(DQuat, DVec3)>], b: &[Option<(DQuat, DVec3)>]) -> Option<(DVec3, DVec3)> {
    let mut m = vec![vec![0.0; 6]; 6];
    let mut g = vec![0.0; 6];
    let mut n = 0;
    for (pa, pb) in a.iter().zip(b) {
        let (Some((qa, ta)), Some((qb, tb))) = (pa, pb) else { continue };
        let (ra, rb) = (glam::DMat3::from_quat(*qa), glam::DMat3::from_quat(*qb));
        // rows: [Ra, -Rb] x = tb - ta
        let rhs = *tb - *ta;
        for r in 0..3 {
            let row: Vec<f64> = (0..3).map(|c| ra.col(c)[r]).chain((0..3).map(|c| -rb.col(c)[r])).collect();
            for i in 0..6 {
                g[i] += row[i] * rhs[r];
                for k in 0..6 {
                    m[i][k] += row[i] * row[k];
                }
            }
        }
        n += 1;
    }
    if n < 20 {
        return None;
    }
    for (i, r) in m.iter_mut().enumerate() {
        r[i] += 1e-6;
    }
    let x = super::linalg::solve_dense(m, g);
    x.iter().all(|v| v.is_finite()).then(|| (DVec3::new(x[0], x[1], x[2]), DVec3::new(x[3], x[4], x[5])))
}

/// Find a template (named, or detected) for a take's markers.
pub fn template_for(take: &Take, name: Option<&str>) -> Result<(Template, Fit), TemplateError> {
    let all = markers::shipped()?;
    let labels: Vec<&str> = take.tracks.iter().filter(|t| t.kind.is_marker()).map(|t| t.name.as_str()).collect();
    match name {
        Some(n) => {
            let t = all.iter().find(|t| t.name == n).ok_or_else(|| {
                TemplateError::no_fit(format!(
                    "no marker-set template {n}: choose one of {}",
                    all.iter().map(|t| t.name.as_str()).collect::<Vec<_>>().join(", ")
                ))
            })?;
            let fit = markers::fit(t, &labels);
            if !fit.missing.is_empty() {
                return Err(TemplateError::no_fit(format!(
                    "the take lacks markers template {n} needs: {}",
                    fit.missing.join(", ")
                )));
            }
            Ok((t.clone(), fit))
        }
        None => markers::detect(all, &labels).map(|(t, f)| (t.clone(), f)),
    }
}

/// Every point's track (lab coordinates), each segment's fit, and the
/// number of calibration frames.
/// Every point per frame, the segments' fits on the take, the fits on the
/// static trial (None: calibrated on the take itself) and the calibration frames.
type Located =
    (HashMap<String, Vec<Option<DVec3>>>, HashMap<String, SegmentFit>, Option<HashMap<String, SegmentFit>>, usize);

/// Calibrate the template and find every point in every frame of the take
/// of `take` (lab coordinates). `calibration` is the markers to calibrate on.
fn locate(t: &Template, take: &Markers, calibration: &Markers) -> Result<Located, String> {
    // calibration on the static trial (or the take), then the same fits applied to the take
    let fit_on = |m: &Markers, calibrated: Option<&HashMap<String, SegmentFit>>| {
        let source = m.take;
        let n = source.frames();
        let calib: Vec<usize> = (0..n).collect();
        let mut pts: HashMap<String, Vec<Option<DVec3>>> = HashMap::new();
        let mut fits: HashMap<String, SegmentFit> = HashMap::new();
        // each segment posed by its own markers alone (for SCoRE, and for the centres below a segment)
        let own_fits: HashMap<&str, SegmentFit> = t
            .segments
            .iter()
            .map(|s| {
                let names: Vec<String> = s.markers.iter().filter(|x| m.has(x)).cloned().collect();
                (s.name.as_str(), fit_segment(&names, n, &|f, nm| m.at(nm, f), &calib))
            })
            .collect();
        for seg in &t.segments {
            let present: Vec<String> = seg.markers.iter().filter(|x| m.has(x)).cloned().collect();
            let mut names = present.clone();
            if present.len() < 3
                && let Some(p) = &seg.proximal
            {
                names.push(p.clone());
            }
            let world =
                |f: usize, name: &str| -> Option<DVec3> { pts.get(name).and_then(|v| v[f]).or_else(|| m.at(name, f)) };
            let mut sf = match calibrated.and_then(|c| c.get(&seg.name)) {
                // the static trial's local coordinates, posed in this take
                Some(c) => {
                    let mut s = SegmentFit {
                        pose_points: c.pose_points.clone(),
                        local: c.local.clone(),
                        poses: vec![None; n],
                        ..Default::default()
                    };
                    for f in 0..n {
                        let (l, w): (Vec<DVec3>, Vec<DVec3>) =
                            s.pose_points.iter().filter_map(|(nm, lp)| Some((*lp, world(f, nm)?))).unzip();
                        if l.len() >= 3 {
                            s.poses[f] = Some(rigid_fit(&l, &w));
                        }
                    }
                    s
                }
                None => fit_segment(&names, n, &world, &calib),
            };
            // frames with two of its points seen: the joint centre above as a third
            if let Some(p) = &seg.proximal {
                pose_with_proximal(&mut sf, p, &world);
            }
            // the points fixed in this segment, in template order
            for p in t.points.iter().filter(|p| p.segment == seg.name) {
                let mut track = vec![None; n];
                if let Rule::Score(s) = &p.rule {
                    // the distal segment's pose from its own markers
                    let dfit = &own_fits[s.distal.as_str()];
                    // a functional centre needs motion: the take's own, even after a static calibration
                    let have = calibrated.and_then(|c| c.get(&seg.name)).and_then(|c| c.local.get(&p.name).copied());
                    let own: Vec<_> = (0..n).map(|f| sf.marker_pose(f)).collect();
                    let local = score(&own, &dfit.poses).map(|(a, _)| a).or(have);
                    if let Some(l) = local {
                        sf.local.insert(p.name.clone(), l);
                    }
                } else if calibrated.is_none() {
                    // the rule on every frame, kept in the segment's frame (mean over frames)
                    let mut acc = (DVec3::ZERO, 0usize);
                    let known: HashMap<String, DVec3> = HashMap::new();
                    for f in 0..n {
                        let mut prev = known.clone();
                        for (k, v) in &pts {
                            if let Some(x) = v[f] {
                                prev.insert(k.clone(), x);
                            }
                        }
                        let r = by_rule(&p.rule, source, m, f, &prev);
                        track[f] = r;
                        if let (Some(r), Some((q, tr))) = (r, sf.marker_pose(f)) {
                            acc.0 += q.inverse() * (r - tr);
                            acc.1 += 1;
                        }
                    }
                    if acc.1 > 0 {
                        sf.local.insert(p.name.clone(), acc.0 / acc.1 as f64);
                    }
                }
                // every frame: the segment's pose where known, else the rule
                let local = sf.local.get(&p.name).copied();
                for f in 0..n {
                    let posed = local.zip(sf.poses[f]).map(|(l, (q, tr))| q * l + tr);
                    track[f] = posed.or(track[f]).or_else(|| {
                        let prev: HashMap<String, DVec3> =
                            pts.iter().filter_map(|(k, v)| Some((k.clone(), v[f]?))).collect();
                        by_rule(&p.rule, source, m, f, &prev)
                    });
                }
                pts.insert(p.name.clone(), track);
            }
            // frames still unposed: the joint centres below it, placed by the segments they move
            pose_with_distal(&mut sf, seg, t, m, &own_fits, &mut pts);
            fits.insert(seg.name.clone(), sf);
        }
        (pts, fits)
    };
    let (calib_pts, calib_fits) = fit_on(calibration, None);
    let frames = calibration.take.frames();
    if std::ptr::eq(calibration.take, take.take) {
        return Ok((calib_pts, calib_fits, None, frames));
    }
    let (pts, fits) = fit_on(take, Some(&calib_fits));
    Ok((pts, fits, Some(calib_fits), frames))
}

/// Of a marker take with a marker-set template: per marker track, the frames
/// whose sample [`SolveOptions::reject`] would set aside at `limit` mm
/// (tracks with some; nothing where no template fits). A label held by
/// several tracks: each of them that holds the sample the solve read.
pub fn inconsistent_samples(take: &Take, limit: f64) -> Vec<(usize, Vec<bool>)> {
    let Ok((t, _)) = template_for(take, None) else { return Vec::new() };
    let m = Markers::new(take, &t, Some(limit));
    let mut v = Vec::new();
    for (name, aside) in &m.set_aside {
        let read = &take.tracks[m.index[name]];
        // every track read as this marker that holds the same sample there (a file may hold a label
        // twice; marking only the one read would leave the solve the other)
        for (i, tr) in
            take.tracks.iter().enumerate().filter(|(_, x)| x.kind.is_marker() && t.marker_of(&x.name) == *name)
        {
            let same = |f: usize| aside[f] && tr.valid[f] && tr.positions[f].distance(read.positions[f]) < 1.0;
            let frames: Vec<bool> = (0..aside.len()).map(same).collect();
            if frames.contains(&true) {
                v.push((i, frames));
            }
        }
    }
    v.sort_by_key(|x| x.0);
    v
}

/// Solve a marker take onto its template's skeleton.
pub fn solve(take: &Take, opts: &SolveOptions) -> Result<Solved, SolveError> {
    solve_onto(take, opts).map_err(SolveError)
}

message_error!(
    /// A marker take that cannot be solved: no template fits, or the static
    /// trial or a segment lacks what the solve needs (the message says which).
    SolveError
);

impl From<TemplateError> for SolveError {
    fn from(e: TemplateError) -> Self {
        SolveError(e.to_string())
    }
}

fn solve_onto(take: &Take, opts: &SolveOptions) -> Result<Solved, String> {
    let (t, fit) = template_for(take, opts.template.as_deref()).map_err(|e| e.to_string())?;
    if let Some(s) = &opts.static_trial {
        let labels: Vec<&str> = s.tracks.iter().filter(|x| x.kind.is_marker()).map(|x| x.name.as_str()).collect();
        let f = markers::fit(&t, &labels);
        if !f.missing.is_empty() {
            return Err(format!("the static trial lacks markers {} needs: {}", t.name, f.missing.join(", ")));
        }
    }
    let m = Markers::new(take, &t, opts.reject);
    let static_markers = opts.static_trial.as_ref().map(|s| Markers::new(s, &t, opts.reject));
    let calm = static_markers.as_ref().unwrap_or(&m);
    let (points, fits, static_fits, calib_frames) = locate(&t, &m, calm)?;
    let n = take.frames();
    let up = take.up_axis();
    // the skeleton: one joint per node, then each segment's markers as fixed points
    let node_idx: HashMap<&str, usize> = t.hierarchy.iter().enumerate().map(|(i, nd)| (nd.track.as_str(), i)).collect();
    let at = |p: &str, f: usize| points.get(p).and_then(|v| v[f]);
    // the rest pose: the frame where most points are found, nearest the middle
    let rest = (0..n)
        .max_by_key(|&f| {
            (t.hierarchy.iter().filter(|nd| at(&nd.point, f).is_some()).count(), usize::MAX - f.abs_diff(n / 2))
        })
        .unwrap_or(0);
    // Each segment is one rigid body: its joint centre, the centres of its children and
    // its markers, all in its own frame (the mean over the frames its pose is known), posed
    // by its pose of the rest frame. One frame's centres would carry that frame's joint
    // play into every frame of the solve.
    let local_of = |seg: &str, point: &str| -> Option<DVec3> {
        let (sf, track) = (fits.get(seg)?, points.get(point)?);
        if let Some(l) = sf.local.get(point) {
            return Some(*l);
        }
        let (sum, k) = (0..n)
            .filter_map(|f| Some((sf.marker_pose(f)?, track[f]?)))
            .fold((DVec3::ZERO, 0usize), |(s, k), ((q, tr), p)| (s + q.inverse() * (p - tr), k + 1));
        (k > 0).then(|| sum / k as f64)
    };
    let rest_pose = |seg: &str| -> Option<(DQuat, DVec3)> {
        let sf = fits.get(seg)?;
        (0..n).filter(|&f| sf.marker_pose(f).is_some()).min_by_key(|f| f.abs_diff(rest)).and_then(|f| sf.marker_pose(f))
    };
    let at_rest = |seg: &str, local: DVec3| rest_pose(seg).map(|(q, tr)| to_y_up(q * local + tr, up));
    let point_at_rest = |seg: &Option<String>, point: &str| {
        let seg = seg.as_deref()?;
        at_rest(seg, local_of(seg, point)?)
    };
    let mut joints: Vec<Joint> = Vec::new();
    let mut sources: Vec<TrackSource> = Vec::new();
    let mut tracks: Vec<Track> = Vec::new();
    let rot = [Channel::Zrot, Channel::Xrot, Channel::Yrot];
    for nd in &t.hierarchy {
        let parent = nd.parent.as_ref().map(|p| node_idx[p.as_str()]);
        // the offset from the rest frame, else from the frame nearest it where both ends are found
        let offset = match parent {
            None => DVec3::ZERO,
            Some(p) => {
                let pp = &t.hierarchy[p].point;
                let seg = &t.hierarchy[p].segment;
                if let (Some(a), Some(b)) = (point_at_rest(seg, &nd.point), point_at_rest(seg, pp)) {
                    (a - b) / 10.0
                } else {
                    let both = |f: usize| Some((at(&nd.point, f)?, at(pp, f)?));
                    let f =
                        (0..n).filter(|&f| both(f).is_some()).min_by_key(|f| f.abs_diff(rest)).ok_or_else(|| {
                            format!(
                                "{}: joint {} cannot be placed: {} and {} are never found in the same frame",
                                take.provenance.path, nd.track, nd.point, pp
                            )
                        })?;
                    let (a, b) = both(f).expect("found");
                    (to_y_up(a, up) - to_y_up(b, up)) / 10.0
                }
            }
        };
        let channels = if parent.is_none() {
            [Channel::Xpos, Channel::Ypos, Channel::Zpos].into_iter().chain(rot).collect()
        } else {
            rot.to_vec()
        };
        joints.push(Joint {
            name: nd.track.clone(),
            parent,
            offset,
            channels,
            axis: DQuat::IDENTITY,
            end_site: None,
            limits: vec![],
        });
        sources.push(TrackSource::Origin(joints.len() - 1));
        let mut tr = Track::new(nd.track.clone(), n);
        for f in 0..n {
            if let Some(p) = at(&nd.point, f) {
                tr.positions[f] = to_y_up(p, up);
                tr.valid[f] = true;
            }
        }
        tracks.push(tr);
    }
    // leaf joints need a bone to rotate: an end site, where the template ends there
    let mut marker_tracks = Vec::new();
    for (ni, nd) in t.hierarchy.iter().enumerate() {
        let Some(seg) = &nd.segment else { continue };
        let Some(sf) = fits.get(seg) else { continue };
        let segment = t.segments.iter().find(|s| &s.name == seg).expect("checked");
        let centre = point_at_rest(&nd.segment, &nd.point).or_else(|| at(&nd.point, rest).map(|p| to_y_up(p, up)));
        for mk in segment.markers.iter().filter(|x| m.has(x)) {
            // the marker where the segment's pose puts it in the rest frame, else where it is seen
            let pos =
                sf.local.get(mk).and_then(|l| at_rest(seg, *l)).or_else(|| m.at(mk, rest).map(|p| to_y_up(p, up)));
            let (Some(c), Some(p)) = (centre, pos) else { continue };
            joints.push(Joint {
                name: format!("{}_{mk}", nd.track),
                parent: Some(ni),
                offset: (p - c) / 10.0,
                channels: vec![],
                axis: DQuat::IDENTITY,
                end_site: None,
                limits: vec![],
            });
            sources.push(TrackSource::Origin(joints.len() - 1));
            let src = &take.tracks[m.index[mk.as_str()]];
            let mut tr = Track::new(mk.clone(), n);
            for f in 0..n {
                // a sample set aside is not seen by the IK either
                tr.valid[f] = m.at(mk, f).is_some();
                tr.positions[f] = to_y_up(src.positions[f], up);
            }
            tr.kind = TrackKind::Marker;
            marker_tracks.push(tracks.len());
            tracks.push(tr);
        }
    }
    // initial motion: the root at its centre, every rotation zero; the IK solves them all.
    // Where the root's segment is not solved, the root starts interpolated between the
    // frames either side, and the IK moves it onto the joints and markers that are found.
    let root_point = &t.hierarchy[0].point;
    let found: Vec<usize> = (0..n).filter(|&f| at(root_point, f).is_some()).collect();
    let root_at = |f: usize| -> DVec3 {
        let cm = |g: usize| to_y_up(at(root_point, g).expect("found"), up) / 10.0;
        match found.binary_search(&f) {
            Ok(_) => cm(f),
            Err(0) => found.first().map_or(DVec3::ZERO, |&g| cm(g)),
            Err(i) if i == found.len() => cm(found[i - 1]),
            Err(i) => {
                let (a, b) = (found[i - 1], found[i]);
                cm(a).lerp(cm(b), (f - a) as f64 / (b - a) as f64)
            }
        }
    };
    let channels: usize = joints.iter().map(|j| j.channels.len()).sum();
    let motion: Vec<Vec<f64>> = (0..n)
        .map(|f| {
            let r = root_at(f);
            let mut row = vec![0.0; channels];
            row[..3].copy_from_slice(&[r.x, r.y, r.z]);
            row
        })
        .collect();
    let skeleton =
        Skeleton { joints, convention: EulerConvention::FirstOutermost, unit_mm: 10.0, motion, track_sources: sources };
    skeleton.validate().map_err(|e| e.to_string())?;
    let mut out = Take {
        frame_rate: take.frame_rate,
        tracks,
        skeleton: Some(skeleton),
        provenance: Provenance {
            path: take.provenance.path.clone(),
            format: Format::Bvh,
            unit: LengthUnit::Centimetre,
            notes: vec![format!("solved onto marker set {}", t.name)],
            warnings: vec![],
            subject: take.provenance.subject.clone(),
            filled: vec![],
            c3d: None,
            first_frame: take.provenance.first_frame,
            start_time: take.provenance.start_time,
            up: None,
        },
    };
    // the root placed by every marker and centre below it, not held at the pelvis centre
    sync_skeleton_with(&mut out, true, opts.power)?;
    // the offsets came from the segments' rigid fits, poses the joint-constrained skeleton
    // cannot all take: measured again in its own, then solved once more
    if opts.refit {
        refit_marker_offsets(&mut out, &marker_tracks);
        sync_skeleton_with(&mut out, true, opts.power)?;
    }
    // the report
    let skel = out.skeleton.as_ref().expect("built");
    let fk = skel.track_positions();
    let unsolvable: Vec<String> = t
        .segments
        .iter()
        .filter(|s| fits.get(&s.name).is_none_or(|f| f.poses.iter().all(|p| p.is_none())))
        .map(|s| s.name.clone())
        .collect();
    let full: Vec<bool> = (0..n)
        .map(|f| {
            t.segments.iter().filter(|s| !unsolvable.contains(&s.name)).all(|s| fits[&s.name].marker_pose(f).is_some())
        })
        .collect();
    // a joint is solved in a frame where its centre and every one above it are found:
    // elsewhere the skeleton is not the data's, and its markers are not scored
    let solved: Vec<Vec<bool>> =
        (0..t.hierarchy.len()).map(|i| (0..n).map(|f| joint_solved(&out, skel, i, f)).collect()).collect();
    let mut residuals = Vec::new();
    let (mut marker_fk, mut unmeasured) = (HashMap::new(), HashMap::new());
    let (mut overall, mut overall_full, mut rigid_full) =
        (Residual::default(), Residual::default(), Residual::default());
    let owner_of = |ti: usize| marker_joint(skel, ti).map(|(_, owner)| owner);
    for &ti in &marker_tracks {
        let tr = &out.tracks[ti];
        let Some(owner) = owner_of(ti) else { continue };
        // where neither it nor another marker of its segment is seen, nothing measures how the
        // segment turns about its joint centres (docs/solve_pinned_notes.md). A marker listed
        // in two segments has a track in each; the last one's places are the ones kept here.
        let mates: Vec<usize> =
            marker_tracks.iter().copied().filter(|&o| o != ti && owner_of(o) == Some(owner)).collect();
        let measured = |f: usize| mates.iter().any(|&o| out.tracks[o].valid[f]);
        // the marker from its own segment's pose (three of its other points seen),
        // else from the solved skeleton where its joint is solved
        let posed = t.segments.iter().filter(|sg| sg.markers.contains(&tr.name)).find_map(|sg| {
            let sf = fits.get(&sg.name)?;
            Some((sf.local.get(&tr.name).copied()?, &sf.poses))
        });
        let from_pose = |f: usize| posed.and_then(|(l, poses)| poses[f].map(|(q, t)| q * l + t));
        let places: Vec<Option<DVec3>> =
            (0..n).map(|f| from_pose(f).or_else(|| solved[owner][f].then(|| from_y_up(fk[ti][f], up)))).collect();
        let unseen: Vec<bool> =
            (0..n).map(|f| from_pose(f).is_none() && solved[owner][f] && !tr.valid[f] && !measured(f)).collect();
        // under each label the take reads as this marker (the kinematic fill looks them up so)
        for label in m.labels_of(&tr.name) {
            marker_fk.insert(label.clone(), places.clone());
            unmeasured.insert(label, unseen.clone());
        }
        let mut r = Residual::default();
        for f in (0..n).filter(|&f| tr.valid[f] && solved[owner][f]) {
            let d = fk[ti][f].distance(tr.positions[f]);
            r.push(d);
            overall.push(d);
            if full[f] {
                overall_full.push(d);
                if let Some(rig) = posed.and_then(|(l, poses)| poses[f].map(|(q, t)| to_y_up(q * l + t, up))) {
                    rigid_full.push(rig.distance(tr.positions[f]));
                }
            }
        }
        residuals.push((tr.name.clone(), r));
    }
    // the calibration's residuals on the frames it used: the static trial's fits there
    let calib_fits = static_fits.as_ref().unwrap_or(&fits);
    let calibration_residuals = marker_tracks
        .iter()
        .map(|&ti| {
            let name = &out.tracks[ti].name;
            let mut r = Residual::default();
            let fit = t.segments.iter().filter(|s| s.markers.contains(name)).find_map(|s| calib_fits.get(&s.name));
            if let Some((sf, l)) = fit.and_then(|sf| Some((sf, sf.local.get(name)?))) {
                for f in 0..calm.take.frames().min(sf.poses.len()) {
                    if let (Some((q, tr)), Some(w)) = (sf.marker_pose(f), calm.at(name, f)) {
                        r.push((q * *l + tr).distance(w));
                    }
                }
            }
            (name.clone(), r)
        })
        .collect();
    let parents = skel.track_parents();
    let bones = t
        .hierarchy
        .iter()
        .enumerate()
        .filter_map(|(i, nd)| {
            let p = parents[i]?;
            let mut l: Vec<f64> = (0..n)
                .filter(|&f| out.tracks[i].valid[f] && out.tracks[p].valid[f])
                .map(|f| out.tracks[i].positions[f].distance(out.tracks[p].positions[f]))
                .collect();
            if l.is_empty() {
                return None;
            }
            l.sort_by(|a, b| a.total_cmp(b));
            Some((nd.track.clone(), l[l.len() / 2]))
        })
        .collect();
    let gaps = out.tracks[..t.hierarchy.len()].iter().map(|t| t.missing_count()).sum();
    let report = SolveReport {
        template: t.name.clone(),
        fit,
        calibration_frames: calib_frames,
        calibrated_on: if opts.static_trial.is_some() {
            "calibrated on the static trial".into()
        } else {
            "calibrated on the take's own frames".into()
        },
        bones,
        calibration_residuals,
        residuals,
        overall,
        overall_full,
        rigid_full,
        unsolvable,
        gaps,
        set_aside: opts.reject.map(|mm| (mm, m.set_aside_counts())),
    };
    // by the take's labels, as `markers` is
    let set_aside = m
        .set_aside
        .iter()
        .flat_map(|(name, v)| m.labels_of(name).into_iter().map(move |label| (label, v.clone())))
        .collect();
    Ok(Solved { take: out, points, markers: marker_fk, unmeasured, set_aside, report })
}

/// A marker track's fixed point in the solved skeleton and the joint of the
/// segment it hangs from.
fn marker_joint(skel: &Skeleton, track: usize) -> Option<(usize, usize)> {
    let TrackSource::Origin(mj) = skel.track_sources[track] else { return None };
    Some((mj, skel.joints[mj].parent?))
}

/// Whether a hierarchy joint of a solved take is solved in a frame: its centre
/// and every one above it found (the hierarchy's joints come first, joint i on
/// track i).
fn joint_solved(take: &Take, skel: &Skeleton, joint: usize, f: usize) -> bool {
    let mut k = Some(joint);
    while let Some(i) = k {
        if !take.tracks[i].valid[f] {
            return false;
        }
        k = skel.joints[i].parent;
    }
    true
}

/// Each marker's offset from its segment's joint, measured again in the solved
/// skeleton: the mean over the frames where the marker is seen and that joint
/// and every one above it are found (the frames the report scores).
fn refit_marker_offsets(take: &mut Take, marker_tracks: &[usize]) {
    let Some(skel) = take.skeleton.as_ref() else { return };
    let poses: Vec<Pose> = skel.motion.iter().map(|row| skel.pose(row)).collect();
    let mut offsets = Vec::new();
    for &ti in marker_tracks {
        let Some((mj, p)) = marker_joint(skel, ti) else { continue };
        let tr = &take.tracks[ti];
        let (mut sum, mut k) = (DVec3::ZERO, 0usize);
        for (f, pose) in poses.iter().enumerate() {
            if tr.valid[f] && joint_solved(take, skel, p, f) {
                sum += pose.rotation[p].inverse() * (tr.positions[f] - pose.position[p]);
                k += 1;
            }
        }
        if k > 0 {
            offsets.push((mj, sum / k as f64 / skel.unit_mm));
        }
    }
    let skel = take.skeleton.as_mut().expect("checked above");
    for (mj, o) in offsets {
        skel.joints[mj].offset = o;
    }
}

/// The skeleton take as it is exported: the joints only, the markers' fixed
/// points dropped (they have no channels, so the motion is unchanged).
pub fn joints_only(solved: &Take) -> Take {
    let mut out = solved.clone();
    let Some(skel) = out.skeleton.as_mut() else { return out };
    let keep: Vec<bool> = skel.joints.iter().map(|j| !j.channels.is_empty()).collect();
    let mut new_index = vec![None; keep.len()];
    let mut joints = Vec::new();
    for (i, j) in skel.joints.iter().enumerate() {
        if keep[i] {
            new_index[i] = Some(joints.len());
            let mut j = j.clone();
            j.parent = j.parent.and_then(|p| new_index[p]);
            joints.push(j);
        }
    }
    let mut tracks = Vec::new();
    let mut sources = Vec::new();
    for (t, s) in out.tracks.iter().zip(&skel.track_sources) {
        let j = s.joint();
        if let Some(nj) = new_index[j] {
            tracks.push(t.clone());
            sources.push(match s {
                TrackSource::Origin(_) => TrackSource::Origin(nj),
                TrackSource::EndSite(_) => TrackSource::EndSite(nj),
            });
        }
    }
    skel.joints = joints;
    skel.track_sources = sources;
    out.tracks = tracks;
    // a joint that ends a chain gets an end site: BVH leaves need one
    for j in 0..skel.joints.len() {
        if !skel.joints.iter().any(|c| c.parent == Some(j)) && skel.joints[j].end_site.is_none() {
            let dir = skel.joints[j].offset.normalize_or_zero();
            skel.joints[j].end_site = Some(if dir == DVec3::ZERO { DVec3::Y } else { dir * 2.0 });
        }
    }
    out
}
