//! Marker-set templates (`assets/marker_sets/*.json`): which markers belong
//! to which body segment, how each joint centre is found, and the skeleton
//! they make. A take's template is detected from its labels, ignoring
//! subject prefixes such as `Matt:`. See `assets/marker_sets/README.md`.

use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Deserialize)]
pub struct Segment {
    pub name: String,
    pub markers: Vec<String>,
    /// A joint centre of the segment above it that moves with this segment
    /// too (a thigh's hip centre): a third point where a segment has two markers.
    pub proximal: Option<String>,
}

/// How a point (a joint centre) is found.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Rule {
    /// A marker itself.
    Marker(String),
    /// The mean of markers or points.
    Mean(Vec<String>),
    /// Harrington et al. 2007 (J Biomech 40:595): the hip centre in the pelvis
    /// frame from pelvic width (ASIS to ASIS) and depth (mid-ASIS to mid-PSIS);
    /// where the file carries the subject's leg length, Hara et al. 2016 (Sci
    /// Rep 6:37707) from it instead, as CGM 2.x does.
    Harrington(Harrington),
    /// Plug-in Gait's chord function: the centre lies in the plane of the
    /// proximal centre, the wand and the marker, half the joint's width (plus
    /// the marker radius) from the marker, square to the proximal centre.
    Chord(Chord),
    /// Plug-in Gait's shoulder centre: the chord from the acromion marker to
    /// the thorax's origin (the jugular-notch marker moved back by the marker
    /// radius) in the plane of the thorax's shoulder wand, the shoulder
    /// offset plus the marker radius below the marker.
    #[serde(rename = "plug_in_gait_shoulder")]
    PigShoulder(PigShoulder),
    /// Plug-in Gait's elbow centre: the chord from the elbow marker to the
    /// shoulder centre, half the elbow width plus the marker radius inwards,
    /// along the normal of the arm's plane (shoulder centre, elbow marker,
    /// wrist-bar midpoint).
    #[serde(rename = "plug_in_gait_elbow")]
    PigElbow(PigArm),
    /// Plug-in Gait's wrist centre: the wrist-bar midpoint moved half the
    /// wrist thickness plus the marker radius, square to the bar and the
    /// forearm.
    #[serde(rename = "plug_in_gait_wrist")]
    PigWrist(PigArm),
    /// SCoRE (Ehrig et al. 2006, J Biomech 39:2798): the point that moves
    /// least between this segment and the `distal` one over the take.
    Score(Score),
}

#[derive(Debug, Clone, Deserialize)]
pub struct Harrington {
    pub side: String,
    #[serde(default = "default_psis")]
    pub psis: Vec<String>,
    #[serde(default = "default_lasi")]
    pub lasi: String,
    #[serde(default = "default_rasi")]
    pub rasi: String,
    /// The subject measurement with the leg length (mm), for Hara et al. 2016.
    #[serde(default)]
    pub leg_length: Option<String>,
}

fn default_psis() -> Vec<String> {
    vec!["LPSI".into(), "RPSI".into(), "SACR".into(), "VSAC".into()]
}
fn default_lasi() -> String {
    "LASI".into()
}
fn default_rasi() -> String {
    "RASI".into()
}

#[derive(Debug, Clone, Deserialize)]
pub struct Chord {
    pub proximal: String,
    pub wand: String,
    pub marker: String,
    /// The subject measurement with the joint's width (C3D `PROCESSING`).
    pub width: String,
    pub default_width_mm: f64,
    #[serde(default = "default_radius")]
    pub marker_radius_mm: f64,
}

fn default_radius() -> f64 {
    7.0
}

/// The markers and measurement of [`Rule::PigShoulder`] (pyCGM's
/// `findshoulderJC`, pyCGM2's `_torso_calibrate`: the same geometry).
#[derive(Debug, Clone, Deserialize)]
pub struct PigShoulder {
    /// `left` or `right`.
    pub side: String,
    /// The acromion marker (`LSHO`).
    pub marker: String,
    /// The thorax's markers: C7, T10, CLAV, STRN, in that order.
    pub thorax: [String; 4],
    /// The subject measurement with the shoulder offset (`LShoulderOffset`).
    pub offset: String,
    pub default_offset_mm: f64,
    #[serde(default = "default_radius")]
    pub marker_radius_mm: f64,
}

/// The points and measurement of [`Rule::PigElbow`] and [`Rule::PigWrist`]
/// (pyCGM's `elbowJointCenter`, pyCGM2's `_upperArm_calibrate` and
/// `_foreArm_calibrate`).
#[derive(Debug, Clone, Deserialize)]
pub struct PigArm {
    pub side: String,
    /// The centre above: the shoulder's for the elbow, the elbow's for the wrist.
    pub proximal: String,
    /// The elbow marker (`LELB`; the elbow only).
    #[serde(default)]
    pub marker: Option<String>,
    /// The wrist bar's thumb-side and little-finger-side markers (`LWRA`, `LWRB`).
    pub wrist: [String; 2],
    /// The subject measurement with the joint's width (`LElbowWidth`, `LWristWidth`).
    pub width: String,
    pub default_width_mm: f64,
    #[serde(default = "default_radius")]
    pub marker_radius_mm: f64,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Score {
    pub distal: String,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Point {
    pub name: String,
    /// The segment the point is fixed in (where its rule's markers are).
    pub segment: String,
    pub rule: Rule,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Node {
    /// The output track's name (CMU-like: `lfemur` is the knee, the femur's far end).
    pub track: String,
    pub point: String,
    pub parent: Option<String>,
    /// The segment this joint's rotation moves (None for an end).
    pub segment: Option<String>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Template {
    pub name: String,
    pub description: String,
    pub segments: Vec<Segment>,
    /// Markers a take must have for the template to apply.
    pub required: Vec<String>,
    /// Groups of which at least one marker is needed (LPSI/RPSI or SACR).
    #[serde(default)]
    pub alternatives: Vec<Vec<String>>,
    pub points: Vec<Point>,
    pub hierarchy: Vec<Node>,
    /// Other names labs give the template's markers, each read as the
    /// template's (bare label → the template's marker): CMU's `LFWT` for
    /// `LASI`, as pyCGM2's translators do.
    #[serde(default)]
    pub aliases: std::collections::BTreeMap<String, String>,
}

impl Template {
    /// Every marker the template knows.
    pub fn markers(&self) -> Vec<&str> {
        let mut m: Vec<&str> = self.segments.iter().flat_map(|s| s.markers.iter().map(|x| x.as_str())).collect();
        m.sort_unstable();
        m.dedup();
        m
    }

    /// The template's name for a take's label: bare ([`bare`]), then read
    /// through [`Template::aliases`].
    pub fn marker_of(&self, label: &str) -> String {
        let b = bare(label);
        self.aliases.get(&b).cloned().unwrap_or(b)
    }

    /// Check the template's own references (a broken template file says what is wrong).
    fn check(&self) -> Result<(), String> {
        let seg = |s: &str| self.segments.iter().any(|x| x.name == s);
        let point = |p: &str| self.points.iter().any(|x| x.name == p);
        let known = |n: &str| point(n) || self.markers().contains(&n);
        let bad = |what: String| Err(what);
        for p in &self.points {
            if !seg(&p.segment) {
                return bad(format!("point {} is in unknown segment {}", p.name, p.segment));
            }
            let refs: Vec<&str> = match &p.rule {
                Rule::Marker(m) => vec![m],
                Rule::Mean(v) => v.iter().map(|s| s.as_str()).collect(),
                Rule::Chord(c) => vec![&c.proximal, &c.wand, &c.marker],
                Rule::Harrington(h) => vec![&h.lasi, &h.rasi],
                Rule::PigShoulder(r) => r.thorax.iter().chain([&r.marker]).map(|s| s.as_str()).collect(),
                Rule::PigElbow(r) if r.marker.is_none() => {
                    return bad(format!("point {}: plug_in_gait_elbow needs the elbow's \"marker\"", p.name));
                }
                Rule::PigElbow(r) | Rule::PigWrist(r) => {
                    r.wrist.iter().chain([&r.proximal]).chain(&r.marker).map(|s| s.as_str()).collect()
                }
                Rule::Score(s) if !seg(&s.distal) => {
                    return bad(format!("point {}: unknown segment {}", p.name, s.distal));
                }
                Rule::Score(_) => vec![],
            };
            if let Some(r) = refs.iter().find(|r| !known(r)) {
                return bad(format!("point {} refers to {r}, which is neither a marker nor a point", p.name));
            }
        }
        let markers = self.markers();
        for (alias, marker) in &self.aliases {
            if !markers.contains(&marker.as_str()) {
                return bad(format!("alias {alias} names {marker}, which is not one of the template's markers"));
            }
            if markers.contains(&alias.as_str()) || bare(alias) != *alias {
                return bad(format!("alias {alias} is a marker of the template or not a bare upper-case label"));
            }
        }
        for n in &self.hierarchy {
            if !point(&n.point) {
                return bad(format!("track {} is at unknown point {}", n.track, n.point));
            }
            if n.parent.as_ref().is_some_and(|p| !self.hierarchy.iter().any(|x| &x.track == p)) {
                return bad(format!("track {}'s parent is not an earlier track", n.track));
            }
        }
        if self.hierarchy.iter().filter(|n| n.parent.is_none()).count() != 1 {
            return bad("the hierarchy needs exactly one root".into());
        }
        Ok(())
    }
}

/// The folder of the shipped templates.
pub fn templates_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/marker_sets")
}

/// A template file that cannot be read or makes no sense, or a take whose
/// markers fit no template: the file where there is one, and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct TemplateError {
    pub file: Option<PathBuf>,
    pub msg: String,
}

impl TemplateError {
    fn in_file(file: &Path, msg: impl Into<String>) -> TemplateError {
        TemplateError { file: Some(file.to_path_buf()), msg: msg.into() }
    }

    pub(crate) fn no_fit(msg: impl Into<String>) -> TemplateError {
        TemplateError { file: None, msg: msg.into() }
    }
}

impl std::fmt::Display for TemplateError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.file {
            Some(p) => write!(f, "{}: {}", p.display(), self.msg),
            None => write!(f, "{}", self.msg),
        }
    }
}

impl std::error::Error for TemplateError {}

pub fn load(path: &Path) -> Result<Template, TemplateError> {
    let text = std::fs::read_to_string(path).map_err(|e| TemplateError::in_file(path, e.to_string()))?;
    let t: Template = serde_json::from_str(&text)
        .map_err(|e| TemplateError::in_file(path, format!("not a marker-set template: {e}")))?;
    t.check().map_err(|m| TemplateError::in_file(path, m))?;
    Ok(t)
}

/// Every shipped template, by name (read once: a solve, the kinematic fill
/// and the editor's sticks each ask for them).
pub fn shipped() -> Result<&'static [Template], TemplateError> {
    static SHIPPED: std::sync::OnceLock<Result<Vec<Template>, TemplateError>> = std::sync::OnceLock::new();
    SHIPPED.get_or_init(read_shipped).as_deref().map_err(Clone::clone)
}

fn read_shipped() -> Result<Vec<Template>, TemplateError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(templates_dir())
        .map_err(|e| TemplateError::in_file(&templates_dir(), e.to_string()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    files.iter().map(|p| load(p)).collect()
}

/// A label as the templates name it: without its subject prefix, in upper
/// case (`Matt:LASI` and `Matt:lasi` → `LASI`): labs differ in case, and
/// no two markers of a set differ only by it.
pub fn bare(label: &str) -> String {
    unprefixed(label).to_ascii_uppercase()
}

/// A label without its subject prefix, as the take spells it (`Matt:lasi` → `lasi`).
fn unprefixed(label: &str) -> &str {
    label.rsplit(':').next().unwrap_or(label).trim()
}

/// How a take's labels fit a template.
#[derive(Debug, Clone)]
pub struct Fit {
    pub template: String,
    /// Required markers (and alternative groups) the take lacks.
    pub missing: Vec<String>,
    /// The take's markers the template does not use.
    pub unused: Vec<String>,
    /// The take's labels read by another name ([`Template::aliases`]), as
    /// `LFWT as LASI`.
    pub read_as: Vec<String>,
    /// Share of the required markers present.
    pub score: f64,
}

/// Fit `labels` (a take's marker tracks) to `t`.
pub fn fit(t: &Template, labels: &[&str]) -> Fit {
    let have: std::collections::HashSet<String> = labels.iter().map(|l| t.marker_of(l)).collect();
    let mut missing: Vec<String> = t.required.iter().filter(|m| !have.contains(m.as_str())).cloned().collect();
    for alt in &t.alternatives {
        if !alt.iter().any(|m| have.contains(m.as_str())) {
            missing.push(alt.join(" or "));
        }
    }
    let known = t.markers();
    // named as the take has them, less the prefix
    let mut unused: Vec<String> = labels
        .iter()
        .filter(|l| !known.contains(&t.marker_of(l).as_str()))
        .map(|l| unprefixed(l).to_string())
        .collect();
    unused.sort();
    unused.dedup();
    let mut read_as: Vec<String> =
        labels.iter().filter_map(|l| t.aliases.get(&bare(l)).map(|m| format!("{} as {m}", unprefixed(l)))).collect();
    read_as.sort();
    read_as.dedup();
    let need = (t.required.len() + t.alternatives.len()).max(1);
    Fit { template: t.name.clone(), score: 1.0 - missing.len() as f64 / need as f64, missing, unused, read_as }
}

/// The template that fits `labels`, or why none does: the closest one and what it lacks.
pub fn detect<'a>(templates: &'a [Template], labels: &[&str]) -> Result<(&'a Template, Fit), TemplateError> {
    let mut fits: Vec<(usize, Fit)> = templates.iter().enumerate().map(|(i, t)| (i, fit(t, labels))).collect();
    // the complete fit that uses the most of the take's markers, else the closest
    fits.sort_by(|a, b| {
        (b.1.missing.is_empty(), b.1.score, std::cmp::Reverse(b.1.unused.len()))
            .partial_cmp(&(a.1.missing.is_empty(), a.1.score, std::cmp::Reverse(a.1.unused.len())))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let Some((i, best)) = fits.into_iter().next() else {
        return Err(TemplateError::no_fit("no marker-set templates"));
    };
    if best.missing.is_empty() {
        Ok((&templates[i], best))
    } else {
        Err(TemplateError::no_fit(format!(
            "the markers fit no marker-set template; the closest is {} ({:.0} % of its markers), which also needs {}",
            best.template,
            100.0 * best.score,
            best.missing.join(", ")
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_templates_load_and_detect_their_own_markers_with_prefixes() {
        let all = shipped().unwrap();
        assert!(all.len() >= 4);
        for t in all {
            let labels: Vec<String> = t.markers().iter().map(|m| format!("Subj:{m}")).collect();
            let refs: Vec<&str> = labels.iter().map(|s| s.as_str()).collect();
            let (found, fit) = detect(all, &refs).unwrap();
            assert!(fit.missing.is_empty(), "{}: {:?}", t.name, fit.missing);
            assert!(found.name == t.name || fit.unused.is_empty(), "{} detected as {}", t.name, found.name);
        }
        // labels in another case, as some labs write them
        let t = all.iter().find(|t| t.name == "helen-hayes").unwrap();
        let labels: Vec<String> = t.markers().iter().map(|m| format!("Pat01:{}", m.to_lowercase())).collect();
        let refs: Vec<&str> = labels.iter().map(|s| s.as_str()).collect();
        let (found, fit) = detect(all, &refs).unwrap();
        assert_eq!(found.name, "helen-hayes");
        assert!(fit.missing.is_empty() && fit.unused.is_empty(), "{fit:?}");
        let e = detect(all, &["LASI", "RASI", "FOO"]).err().unwrap();
        assert!(e.file.is_none() && e.msg.contains("closest") && e.msg.contains("LKNE"), "{e}");
    }

    #[test]
    fn an_arm_rule_missing_a_marker_or_naming_an_unknown_one_is_a_broken_template() {
        let text = std::fs::read_to_string(templates_dir().join("plug-in-gait-full.json")).unwrap();
        let broken = |from: &str, to: &str| {
            assert!(text.contains(from));
            let t: Template = serde_json::from_str(&text.replacen(from, to, 1)).unwrap();
            t.check().err().unwrap()
        };
        let e = broken(r#""marker": "LELB", "#, "");
        assert!(e.contains("LEJC") && e.contains("elbow"), "{e}");
        let e = broken(
            r#""wrist": ["RWRA", "RWRB"], "width": "RWristWidth""#,
            r#""wrist": ["RWRA", "RWRX"], "width": "RWristWidth""#,
        );
        assert!(e.contains("RWJC") && e.contains("RWRX"), "{e}");
        let e = broken(
            r#""thorax": ["C7", "T10", "CLAV", "STRN"], "offset": "RShoulderOffset""#,
            r#""thorax": ["C7", "T11", "CLAV", "STRN"], "offset": "RShoulderOffset""#,
        );
        assert!(e.contains("RSJC") && e.contains("T11"), "{e}");
        let e = broken(r#""RBAC": "RBAK""#, r#""RBAC": "RBAX""#);
        assert!(e.contains("RBAC") && e.contains("RBAX"), "{e}");
        let e = broken(r#""RBAC": "RBAK""#, r#""LASI": "RBAK""#);
        assert!(e.contains("alias LASI"), "{e}");
    }

    /// CMU's 41-marker set (mocap.cs.cmu.edu) names Plug-in Gait's markers its
    /// own way: its labels, with a subject prefix, fit the full-body template
    /// through the aliases, the renamed ones said, the extra ones unused.
    #[test]
    fn cmus_41_marker_labels_fit_plug_in_gait_full_body() {
        let cmu = "LFHD RFHD LBHD RBHD C7 T10 CLAV STRN RBAC LSHO LUPA LELB LFRM LWRA LWRB LFIN RSHO RUPA RELB \
                   RFRM RWRA RWRB RFIN LFWT RFWT LBWT RBWT LTHI LKNE LSHN LANK LHEE LTOE LMT5 RTHI RKNE RSHN \
                   RANK RHEE RTOE RMT5";
        let labels: Vec<String> = cmu.split_whitespace().map(|m| format!("86:{m}")).collect();
        assert_eq!(labels.len(), 41);
        let refs: Vec<&str> = labels.iter().map(|s| s.as_str()).collect();
        let (t, fit) = detect(shipped().unwrap(), &refs).unwrap();
        assert_eq!(t.name, "plug-in-gait-full");
        assert!(fit.missing.is_empty(), "{fit:?}");
        assert_eq!(fit.unused, ["LMT5", "RMT5"]);
        assert!(fit.read_as.contains(&"LFWT as LASI".to_string()) && fit.read_as.len() == 7, "{fit:?}");
        assert_eq!(t.marker_of("86:lshn"), "LTIB");
    }
}
