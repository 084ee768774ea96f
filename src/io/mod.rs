//! Readers and writers. Every failure is an [`IoError`] naming the file (and
//! the line or byte offset where known); no reader panics, and writers write
//! atomically so a failed export leaves nothing half-written.

pub mod asf_amc;
pub mod bvh;
pub mod c3d;
pub mod force_plates;
pub mod trc;

use crate::domain::{Format, LengthUnit, Take};
use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A reader or writer failure with its location.
#[derive(Debug, Clone)]
pub struct IoError {
    pub file: PathBuf,
    pub line: Option<usize>,
    pub byte: Option<u64>,
    pub msg: String,
}

impl IoError {
    pub fn new(file: &Path, msg: impl Into<String>) -> IoError {
        IoError { file: file.to_path_buf(), line: None, byte: None, msg: msg.into() }
    }

    pub fn at_line(file: &Path, line: usize, msg: impl Into<String>) -> IoError {
        IoError { line: Some(line), ..IoError::new(file, msg) }
    }

    pub fn at_byte(file: &Path, byte: u64, msg: impl Into<String>) -> IoError {
        IoError { byte: Some(byte), ..IoError::new(file, msg) }
    }
}

impl fmt::Display for IoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if let Some(b) = self.byte {
            write!(f, " (byte {b})")?;
        }
        write!(f, ": {}", self.msg)
    }
}

impl std::error::Error for IoError {}

pub type IoResult<T> = Result<T, IoError>;

/// Options a user can give a reader.
#[derive(Debug, Clone, Default)]
pub struct ReadOptions {
    /// ASF skeleton for an AMC file; found beside it when absent.
    pub skeleton: Option<PathBuf>,
    /// Unit of BVH files, which do not say (centimetres when absent).
    pub bvh_unit: Option<LengthUnit>,
}

/// Read any supported file, chosen by extension.
pub fn read_take(path: &Path, opts: &ReadOptions) -> IoResult<Take> {
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("asf")) {
        return Err(IoError::new(
            path,
            "an .asf file is a skeleton without motion: open the .amc beside it (its skeleton is found automatically)",
        ));
    }
    let format = Format::from_path(path)
        .ok_or_else(|| IoError::new(path, "unknown file type: expected .bvh, .amc (with .asf), .c3d or .trc"))?;
    let bytes = std::fs::read(path).map_err(|e| IoError::new(path, format!("cannot read: {e}")))?;
    let take = match format {
        Format::Bvh => bvh::read(path, &bytes, opts.bvh_unit.unwrap_or(LengthUnit::Centimetre))?,
        Format::AsfAmc => {
            let asf = match &opts.skeleton {
                Some(p) => p.clone(),
                None => asf_amc::find_skeleton(path)?,
            };
            let asf_bytes =
                std::fs::read(&asf).map_err(|e| IoError::new(&asf, format!("cannot read skeleton: {e}")))?;
            asf_amc::read(&asf, &asf_bytes, path, &bytes)?
        }
        Format::C3d => c3d::read(path, &bytes)?,
        Format::Trc => trc::read(path, &bytes)?,
    };
    let mut take = take;
    // the fill records: a C3D's own GAPLESS group, else the sidecar beside the file;
    // either is checked against the take the same way
    let records_from = if format == Format::C3d {
        "its GAPLESS group".to_string()
    } else {
        read_sidecar(path, &mut take);
        sidecar_path(path).display().to_string()
    };
    let n = take.frames();
    let fits = |r: &crate::domain::FillRecord| {
        take.track_index(&r.track).is_some() && r.start.checked_add(r.len).is_some_and(|end| end <= n)
    };
    if !take.provenance.filled.iter().all(fits) {
        take.provenance.filled.clear();
        take.provenance.warnings.push(format!("{records_from} does not fit this take: ignored"));
    }
    take.validate().map_err(|m| IoError::new(path, m.0))?;
    Ok(take)
}

/// `FILE.gapless.json` beside a TRC, BVH or AMC: which samples Gapless filled.
pub fn sidecar_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".gapless.json");
    PathBuf::from(s)
}

/// Read the fill records beside a file (a damaged one is ignored and said so);
/// [`read_take`] checks they fit the take.
fn read_sidecar(path: &Path, take: &mut Take) {
    let side = sidecar_path(path);
    let Ok(text) = std::fs::read_to_string(&side) else { return };
    match serde_json::from_str::<Vec<crate::domain::FillRecord>>(&text) {
        Ok(recs) => take.provenance.filled = recs,
        Err(e) => take.provenance.warnings.push(format!("{} is damaged ({e}): ignored", side.display())),
    }
}

/// Write a take in the format its extension names.
pub fn write_take(path: &Path, take: &Take) -> IoResult<Vec<String>> {
    let format = Format::from_path(path)
        .ok_or_else(|| IoError::new(path, "unknown output type: expected .bvh, .amc, .c3d or .trc"))?;
    // an inconsistent take (a bug upstream) is an error naming the file, not a panic in a writer
    take.validate().map_err(|m| IoError::new(path, format!("not written: {m}")))?;
    let mut warnings = Vec::new();
    let bytes = match format {
        Format::C3d => c3d::write(take, &mut warnings),
        Format::Trc => {
            // a TRC holds marker positions: a model's outputs (angles, forces, moments, powers)
            // stored as points in a C3D are not written as if they were markers
            if !take.tracks.iter().any(|t| t.kind.is_output()) {
                trc::write(take, path)
            } else {
                let mut markers = take.clone();
                let outputs = markers.drop_outputs();
                if markers.tracks.is_empty() {
                    return Err(IoError::new(
                        path,
                        "not written: the take holds no marker positions, only a model's outputs",
                    ));
                }
                warnings.push(format!(
                    "{outputs} model outputs (angles, forces, moments, powers) are not marker positions: not written \
                     to the TRC"
                ));
                trc::write(&markers, path)
            }
        }
        Format::Bvh => bvh::write(take).map_err(|m| IoError::new(path, m))?,
        Format::AsfAmc => asf_amc::write_amc(take).map_err(|m| IoError::new(path, m))?,
    };
    write_atomic(path, &bytes)?;
    // a C3D keeps its fill records inside; the other formats beside them (and a stale one goes)
    if format != Format::C3d {
        let side = sidecar_path(path);
        if take.provenance.filled.is_empty() {
            let _ = std::fs::remove_file(&side);
        } else {
            let json = serde_json::to_vec_pretty(&take.provenance.filled)
                .map_err(|e| IoError::new(&side, format!("cannot encode: {e}")))?;
            write_atomic(&side, &json)?;
        }
    }
    Ok(warnings)
}

/// Write a take for export: for BVH and AMC, first solve the skeleton's
/// rotations on the frames whose positions were filled (see
/// [`crate::domain::ik`]), so the channels reproduce the fills. Returns the
/// writer's warnings and the solve's report.
pub fn export_take(path: &Path, take: &Take) -> IoResult<(Vec<String>, Option<crate::domain::ik::IkReport>)> {
    let format = Format::from_path(path);
    let needs_ik = matches!(format, Some(Format::Bvh | Format::AsfAmc)) && take.skeleton.is_some();
    if !needs_ik {
        return Ok((write_take(path, take)?, None));
    }
    let mut solved = take.clone();
    let report = crate::domain::ik::sync_skeleton(&mut solved).map_err(|m| IoError::new(path, m))?;
    Ok((write_take(path, &solved)?, report))
}

/// What an export did besides writing: the IK's report, and for a marker
/// take written as BVH, the marker-set solve's.
#[derive(Debug, Default)]
pub struct ExportReport {
    pub warnings: Vec<String>,
    pub ik: Option<crate::domain::ik::IkReport>,
    pub solve: Option<crate::domain::solve::SolveReport>,
}

/// [`export_take`], where a marker take written as BVH (or AMC) is first
/// solved onto its marker-set template's skeleton
/// ([`crate::domain::solve`]). Nothing is written if the solve fails.
pub fn export_take_solving(
    path: &Path,
    take: &Take,
    opts: &crate::domain::solve::SolveOptions,
) -> IoResult<ExportReport> {
    let format = Format::from_path(path);
    if matches!(format, Some(Format::Bvh | Format::AsfAmc)) && take.skeleton.is_none() {
        // a marker set that cannot be solved is the input's problem: name it
        let solved = crate::domain::solve::solve(take, opts).map_err(|m| {
            IoError::new(Path::new(&take.provenance.path), format!("cannot write {}: {m}", path.display()))
        })?;
        // the solve's own motion, whose residuals the report gives: not fitted again to the
        // joint centres alone, as a filled take's positions are
        let joints = crate::domain::solve::joints_only(&solved.take);
        let warnings = write_take(path, &joints)?;
        return Ok(ExportReport { warnings, ik: None, solve: Some(solved.report) });
    }
    let (warnings, ik) = export_take(path, take)?;
    Ok(ExportReport { warnings, ik, solve: None })
}

/// Write through a temporary file in the same folder, then rename over.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> IoResult<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().ok_or_else(|| IoError::new(path, "no file name"))?;
    let tmp = dir.join(format!(".{}.{}.tmp", name.to_string_lossy(), std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(IoError::new(path, format!("cannot write: {e}")));
    }
    Ok(())
}

/// Do two paths name the same file (after resolving links and `..`)?
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Run a third-party parser, turning a panic inside it into an error.
pub(crate) fn no_panic<T>(path: &Path, what: &str, f: impl FnOnce() -> T) -> IoResult<T> {
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    std::panic::set_hook(hook);
    r.map_err(|e| {
        let detail = e
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        IoError::new(path, format!("{what} failed on malformed input ({detail})"))
    })
}

/// Parse a float that must be finite.
pub(crate) fn parse_finite(path: &Path, line: usize, s: &str) -> IoResult<f64> {
    let v: f64 = s.parse().map_err(|_| IoError::at_line(path, line, format!("'{s}' is not a number")))?;
    if !v.is_finite() {
        return Err(IoError::at_line(path, line, format!("'{s}' is not a finite number")));
    }
    Ok(v)
}

/// Shortest text that reads back as the same f32 (full precision).
pub(crate) fn fmt_f32(v: f64) -> String {
    let f = v as f32;
    if f == 0.0 { "0".to_string() } else { format!("{f}") }
}
