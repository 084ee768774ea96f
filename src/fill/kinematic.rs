//! Kinematic fill (QTM's, after a skeleton solve): a missing marker is
//! where the solved skeleton puts it, from its calibrated place on its
//! segment ([`crate::domain::solve`]). The skeleton is solved from the
//! markers that are seen, so a gap is filled from its segment's other
//! markers and the joints either side. Each interior fill is then shifted to
//! meet the samples at its ends, as the PCA fill is. Where the segment
//! cannot be solved in a frame, the gap falls back to linear interpolation
//! (held at a track's ends), and the result counts those samples.

use super::interp::linear_or_hold;
use super::{FillError, FillMethod, FillResult, GapFill, Progress};
use crate::domain::solve::{SolveOptions, solve};
use crate::domain::{Gap, Take, markers};

#[derive(Debug, Clone, Default)]
pub struct Kinematic {
    /// A template by name (None: detected from the labels).
    pub template: Option<String>,
}

impl FillMethod for Kinematic {
    fn name(&self) -> &'static str {
        "kinematic"
    }

    fn unsuited(&self, take: &Take) -> Option<String> {
        crate::domain::solve::template_for(take, self.template.as_deref()).err().map(|e| e.to_string())
    }

    fn fill(&self, take: &Take, gaps: &[Gap], progress: &Progress) -> Result<FillResult, FillError> {
        progress.check(0.0)?;
        // a take whose skeleton cannot be solved at all is filled linearly, and says why
        let solved = solve(take, &SolveOptions { template: self.template.clone(), static_trial: None });
        progress.check(0.8)?;
        let (solved, why) = match solved {
            Ok(s) => (Some(s), None),
            Err(e) => (None, Some(e)),
        };
        let n = take.frames();
        let mut out = FillResult::default();
        let mut fell_back = (0usize, 0usize);
        for g in gaps {
            let est = solved.as_ref().and_then(|s| s.markers.get(markers::bare(&take.tracks[g.track].name)));
            let frames: Option<Vec<glam::DVec3>> =
                est.and_then(|e| (g.start..g.end()).map(|f| e[f]).collect::<Option<Vec<_>>>());
            let positions = match frames {
                Some(mut p) => {
                    // meet the observed samples at the ends, where the skeleton is solved there too
                    let t = &take.tracks[g.track];
                    let at = |f: usize| est.and_then(|e| e[f]);
                    if g.is_interior(n)
                        && let (Some(a), Some(b)) = (at(g.start - 1), at(g.end()))
                    {
                        let (e0, e1) = (a - t.positions[g.start - 1], b - t.positions[g.end()]);
                        for (k, q) in p.iter_mut().enumerate() {
                            *q -= e0.lerp(e1, (k + 1) as f64 / (g.len + 1) as f64);
                        }
                    }
                    p
                }
                None => {
                    let p = linear_or_hold(take, g);
                    let Some(p) = p else { continue };
                    fell_back = (fell_back.0 + 1, fell_back.1 + g.len);
                    p
                }
            };
            out.fills.push(GapFill { gap: *g, positions });
        }
        out.fallback_samples = fell_back.1;
        if let Some(why) = why {
            out.notes
                .push(format!("kinematic: the skeleton could not be solved ({why}): every gap was filled linearly"));
        } else if fell_back.0 > 0 {
            out.notes.push(format!(
                "kinematic: {} samples in {} gaps fell back to linear interpolation: their segment could not be solved there",
                fell_back.1, fell_back.0
            ));
        }
        progress.check(1.0)?;
        Ok(out)
    }
}
