//! Session files (`.gapless`), the autosave recovery file and the
//! recent-files list.
//!
//! A session stores what the user did, not the take: the source file's path
//! and content hash, the gaps simulated on it (compare mode), the preview,
//! and the undo and redo history as after-states (an edit's before-states
//! are rebuilt by replaying it on the re-read source). A take is stored
//! whole only when it has no file behind it. Layout: the magic line
//! `GAPLESS SESSION\n`, a u32 version (3; 2 is read too), a u32-length-prefixed JSON header
//! (source, hash, frames, track names, fill method), then a little-endian
//! binary body; positions in hundredths of a millimetre, as second
//! differences along each run (a smooth fill takes about a byte a
//! coordinate). Loading
//! checks every index against the take and says what is wrong, never panics.
//! Saving takes a [`Snapshot`] on the caller's thread (shared, not copied),
//! then encodes and writes it atomically on a background thread
//! ([`save_in_background`]).

use super::document::{Document, Edit, Simulated, Source, content_hash};
use crate::domain::{Gap, Take};
use crate::fill::{GapChoice, GapFill};
use crate::io::{IoError, ReadOptions, write_atomic};
use glam::DVec3;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub const EXTENSION: &str = "gapless";
const MAGIC: &[u8; 16] = b"GAPLESS SESSION\n";
const VERSION: u32 = 3;
/// The oldest version this Gapless reads: version 2 had no per-gap choices in its edits.
const OLDEST_VERSION: u32 = 2;
/// Positions are stored in hundredths of a millimetre.
const QUANTUM: f64 = 100.0;

/// Gapless's own data folder (`$XDG_DATA_HOME/gapless` or `~/.local/share/gapless`).
pub fn data_dir() -> PathBuf {
    std::env::var_os("XDG_DATA_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")))
        .unwrap_or_else(std::env::temp_dir)
        .join("gapless")
}

pub fn recovery_path() -> PathBuf {
    data_dir().join(format!("recovery.{EXTENSION}"))
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Header {
    source: Option<String>,
    /// FNV-1a 64 of the source's bytes, hex.
    source_hash: Option<String>,
    frames: usize,
    tracks: Vec<String>,
    preview_method: String,
    simulated: Option<(String, u64)>,
    /// A take with no file behind it, whole.
    take: Option<Take>,
}

// ---- encoding ----

struct Out(Vec<u8>);

impl Out {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u32(&mut self, v: usize) {
        self.0.extend_from_slice(&(v as u32).to_le_bytes());
    }
    fn f32(&mut self, v: f64) {
        self.0.extend_from_slice(&(v as f32).to_le_bytes());
    }
    fn str(&mut self, s: &str) {
        self.u32(s.len());
        self.0.extend_from_slice(s.as_bytes());
    }
    fn gap(&mut self, g: &Gap) {
        self.u32(g.track);
        self.u32(g.start);
        self.u32(g.len);
    }
    fn fill(&mut self, f: &GapFill) {
        self.gap(&f.gap);
        self.points(&f.positions);
    }
    fn varint(&mut self, v: i64) {
        // zigzag, then 7 bits a byte
        let mut u = ((v << 1) ^ (v >> 63)) as u64;
        while u >= 0x80 {
            self.0.push((u as u8) | 0x80);
            u >>= 7;
        }
        self.0.push(u as u8);
    }
    /// A run of positions: in hundredths of a millimetre, the first whole,
    /// then second differences (a fill is smooth: most are a byte).
    fn points(&mut self, ps: &[DVec3]) {
        let q: Vec<[i64; 3]> = ps.iter().map(|p| [p.x, p.y, p.z].map(|x| (x * QUANTUM).round() as i64)).collect();
        for (k, v) in q.iter().enumerate() {
            for a in 0..3 {
                let d = match k {
                    0 => v[a],
                    1 => v[a] - q[0][a],
                    _ => (v[a] - q[k - 1][a]) - (q[k - 1][a] - q[k - 2][a]),
                };
                self.varint(d);
            }
        }
    }
    /// What `auto` chose per gap: the method, the expected error, the candidates' probe errors.
    fn choices(&mut self, choices: &[GapChoice]) {
        self.u32(choices.len());
        for c in choices {
            self.gap(&c.gap);
            self.str(&c.method);
            self.f32(c.expected_error_cm.unwrap_or(f64::NAN));
            self.u32(c.candidates.len());
            for (m, e) in &c.candidates {
                self.str(m);
                self.f32(*e);
            }
        }
    }
    /// An edit as after-states: per change the validity bits, and the
    /// positions of the samples it leaves valid; an accept's choices (what
    /// the exported file records per gap).
    fn edit(&mut self, e: &Edit) {
        self.str(&e.label);
        self.str(e.method.as_deref().unwrap_or(""));
        self.u32(e.changes.len());
        for c in &e.changes {
            self.u32(c.track);
            self.u32(c.start);
            self.u32(c.after.len());
            for chunk in c.after.chunks(8) {
                self.u8(chunk.iter().enumerate().fold(0u8, |b, (i, (_, v))| b | ((*v as u8) << i)));
            }
            let valid: Vec<DVec3> = c.after.iter().filter(|(_, v)| *v).map(|(p, _)| *p).collect();
            self.points(&valid);
        }
        self.u32(e.preview_removed.len());
        for f in &e.preview_removed {
            // an accepted fill is the change at its gap: no need to store it twice
            let same = e.changes.iter().any(|c| {
                c.track == f.gap.track
                    && c.start == f.gap.start
                    && c.after.iter().map(|a| a.0).eq(f.positions.iter().copied())
            });
            self.gap(&f.gap);
            self.u8(same as u8);
            if !same {
                self.points(&f.positions);
            }
        }
        self.choices(&e.choices);
    }
}

/// What a save writes, taken from the document on the UI thread: the
/// history is shared ([`Arc`]), so this copies only the preview and the
/// header, and the encoding runs on the writer's thread.
pub struct Snapshot {
    header: Header,
    removed: Vec<Gap>,
    preview: Vec<GapFill>,
    choices: Vec<GapChoice>,
    undo: Vec<Arc<Edit>>,
    redo: Vec<Arc<Edit>>,
}

impl Snapshot {
    pub fn of(doc: &Document) -> Result<Snapshot, String> {
        let take = doc.take.as_ref().ok_or("no take to save")?;
        let header = Header {
            source: doc.source.as_ref().map(|s| s.path.display().to_string()),
            source_hash: doc.source.as_ref().map(|s| format!("{:016x}", s.hash)),
            frames: take.frames(),
            tracks: take.tracks.iter().map(|t| t.name.clone()).collect(),
            preview_method: doc.preview_method.clone(),
            simulated: doc.simulated.as_ref().map(|s| (s.protocol.clone(), s.seed)),
            // no file behind the take: it goes in whole (as it was opened, before the edits)
            take: if doc.source.is_none() { doc.original.clone() } else { None },
        };
        let (undo, redo) = doc.history();
        Ok(Snapshot {
            header,
            removed: doc.simulated.as_ref().map(|s| s.removed.clone()).unwrap_or_default(),
            preview: doc.preview.clone(),
            choices: doc.preview_choices.clone(),
            undo: undo.to_vec(),
            redo: redo.to_vec(),
        })
    }

    /// The session's bytes.
    pub fn encode(&self) -> Result<Vec<u8>, String> {
        let json = serde_json::to_vec(&self.header).map_err(|e| format!("cannot encode the session: {e}"))?;
        let mut o = Out(Vec::with_capacity(json.len() + 1024));
        o.0.extend_from_slice(MAGIC);
        o.0.extend_from_slice(&VERSION.to_le_bytes());
        o.u32(json.len());
        o.0.extend_from_slice(&json);
        o.u32(self.removed.len());
        self.removed.iter().for_each(|g| o.gap(g));
        o.u32(self.preview.len());
        self.preview.iter().for_each(|f| o.fill(f));
        o.choices(&self.choices);
        o.u32(self.undo.len());
        self.undo.iter().for_each(|e| o.edit(e));
        o.u32(self.redo.len());
        self.redo.iter().for_each(|e| o.edit(e));
        Ok(o.0)
    }
}

/// The session's bytes. `source` is the file behind the take, if any.
pub fn encode(doc: &Document) -> Result<Vec<u8>, String> {
    Snapshot::of(doc)?.encode()
}

// ---- decoding ----

struct In<'a> {
    b: &'a [u8],
    at: usize,
}

impl In<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        let s = self.b.get(self.at..self.at.checked_add(n).ok_or("length overflows")?).ok_or_else(|| {
            format!("ends at byte {} where {n} more bytes were expected (a damaged session)", self.b.len())
        })?;
        self.at += n;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<usize, String> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    }
    fn f32(&mut self) -> Result<f64, String> {
        let b = self.take(4)?;
        Ok(f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64)
    }
    fn str(&mut self) -> Result<String, String> {
        let n = self.u32()?;
        String::from_utf8(self.take(n)?.to_vec()).map_err(|_| "a label is not UTF-8".to_string())
    }
    /// A gap that must lie inside a take of `frames` × `tracks`.
    fn gap(&mut self, frames: usize, tracks: usize) -> Result<Gap, String> {
        let (track, start, len) = (self.u32()?, self.u32()?, self.u32()?);
        if track >= tracks || len == 0 || start.checked_add(len).is_none_or(|e| e > frames) {
            return Err(format!(
                "frames {}..{} of track {track} lie outside the take ({frames} frames, {tracks} tracks)",
                start + 1,
                start.saturating_add(len)
            ));
        }
        Ok(Gap { track, start, len })
    }
    fn fill(&mut self, frames: usize, tracks: usize) -> Result<GapFill, String> {
        let gap = self.gap(frames, tracks)?;
        let positions = self.points(gap.len)?;
        Ok(GapFill { gap, positions })
    }
    fn varint(&mut self) -> Result<i64, String> {
        let mut u: u64 = 0;
        for shift in (0..64).step_by(7) {
            let b = self.u8()?;
            u |= ((b & 0x7f) as u64) << shift;
            if b & 0x80 == 0 {
                return Ok(((u >> 1) as i64) ^ -((u & 1) as i64));
            }
        }
        Err(format!("a number before byte {} runs on (a damaged session)", self.at))
    }
    /// `n` positions written by `Out::points`.
    fn points(&mut self, n: usize) -> Result<Vec<DVec3>, String> {
        let mut q: Vec<[i64; 3]> = Vec::with_capacity(n.min(1 << 20));
        for k in 0..n {
            let mut v = [0i64; 3];
            for a in 0..3 {
                let d = self.varint()?;
                v[a] = match k {
                    0 => d,
                    1 => q[0][a].checked_add(d).ok_or("a position overflows")?,
                    _ => {
                        let step = q[k - 1][a].checked_sub(q[k - 2][a]).ok_or("a position overflows")?;
                        q[k - 1][a].checked_add(step).and_then(|x| x.checked_add(d)).ok_or("a position overflows")?
                    }
                };
            }
            q.push(v);
        }
        Ok(q.iter().map(|v| DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64) / QUANTUM).collect())
    }
    fn choices(&mut self, frames: usize, tracks: usize) -> Result<Vec<GapChoice>, String> {
        let n = self.u32()?;
        let mut choices = Vec::new();
        for _ in 0..n {
            let gap = self.gap(frames, tracks)?;
            let method = self.str()?;
            let e = self.f32()?;
            let k = self.u32()?;
            let candidates = (0..k).map(|_| Ok((self.str()?, self.f32()?))).collect::<Result<Vec<_>, String>>()?;
            choices.push(GapChoice { gap, method, expected_error_cm: e.is_finite().then_some(e), candidates });
        }
        Ok(choices)
    }
    /// An edit; `with_choices`: the session's version stores its choices.
    fn edit(&mut self, frames: usize, tracks: usize, with_choices: bool) -> Result<Recorded, String> {
        let label = self.str()?;
        let method = Some(self.str()?).filter(|m| !m.is_empty());
        let n = self.u32()?;
        let mut changes = Vec::new();
        for _ in 0..n {
            let g = self.gap(frames, tracks)?;
            let bits = self.take(g.len.div_ceil(8))?.to_vec();
            let valid: Vec<bool> = (0..g.len).map(|k| bits[k / 8] & (1 << (k % 8)) != 0).collect();
            let mut pts = self.points(valid.iter().filter(|v| **v).count())?.into_iter();
            let after: Vec<Option<DVec3>> = valid.iter().map(|v| if *v { pts.next() } else { None }).collect();
            changes.push((g.track, g.start, after));
        }
        let m = self.u32()?;
        let mut removed = Vec::new();
        for _ in 0..m {
            let gap = self.gap(frames, tracks)?;
            let positions = if self.u8()? == 1 {
                let c = changes
                    .iter()
                    .find(|c| c.0 == gap.track && c.1 == gap.start && c.2.len() == gap.len)
                    .ok_or("a removed preview refers to a change the edit does not have")?;
                c.2.iter().map(|p| p.ok_or("an accepted sample is not valid")).collect::<Result<_, _>>()?
            } else {
                self.points(gap.len)?
            };
            removed.push(GapFill { gap, positions });
        }
        let choices = if with_choices { self.choices(frames, tracks)? } else { vec![] };
        Ok(Recorded { label, method, changes, removed, choices })
    }
}

/// An edit as a session holds it: after-states only.
struct Recorded {
    label: String,
    method: Option<String>,
    /// (track, start, after: the position where the sample is valid)
    changes: Vec<(usize, usize, Vec<Option<DVec3>>)>,
    removed: Vec<GapFill>,
    choices: Vec<GapChoice>,
}

/// Turn decoded after-states into the take's own (an invalid sample keeps
/// the position the take has there) and replay the edit.
fn replay(doc: &mut Document, Recorded { label, method, changes, removed, choices }: Recorded) {
    let Some(take) = doc.take.as_ref() else { return };
    let after = changes
        .into_iter()
        .map(|(track, start, a)| {
            let t = &take.tracks[track];
            let vals =
                a.iter().enumerate().map(|(k, p)| p.map_or((t.positions[start + k], false), |p| (p, true))).collect();
            (track, start, vals)
        })
        .collect();
    doc.replay(label, after, removed, method, choices);
}

/// A loaded session: the document, and what the user should be told.
pub struct Loaded {
    pub doc: Document,
    pub notes: Vec<String>,
}

/// Read a session, re-reading its source take.
pub fn load(path: &Path) -> Result<Loaded, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::new(path, format!("cannot read: {e}")))?;
    decode(&bytes).map_err(|m| IoError::new(path, m))
}

/// A session from its bytes (the fuzz target's entry point; [`load`] reads the file).
pub fn decode(bytes: &[u8]) -> Result<Loaded, String> {
    if bytes.len() < 20 || &bytes[..16] != MAGIC {
        return Err("not a Gapless session (no GAPLESS SESSION header)".into());
    }
    let version = u32::from_le_bytes([bytes[16], bytes[17], bytes[18], bytes[19]]);
    if !(OLDEST_VERSION..=VERSION).contains(&version) {
        return Err(format!(
            "session version {version} is not supported (this Gapless reads versions {OLDEST_VERSION} to {VERSION})"
        ));
    }
    let with_choices = version >= 3;
    let mut r = In { b: bytes, at: 20 };
    let hlen = r.u32()?;
    let header: Header = serde_json::from_slice(r.take(hlen)?).map_err(|e| format!("damaged session header: {e}"))?;
    let mut notes = Vec::new();
    let (source, mut take) = match (&header.source, header.take) {
        (Some(p), _) => {
            let p = PathBuf::from(p);
            let src = std::fs::read(&p).map_err(|e| format!("its take {} cannot be read: {e}", p.display()))?;
            let hash = content_hash(&src);
            if header.source_hash.as_deref() != Some(&format!("{hash:016x}")) {
                notes.push(format!("{} changed since the session was saved", p.display()));
            }
            let t = crate::io::read_take(&p, &ReadOptions::default()).map_err(|e| e.to_string())?;
            (Some(Source { path: p, hash }), t)
        }
        (None, Some(t)) => {
            t.validate().map_err(|e| e.0)?;
            (None, t)
        }
        (None, None) => return Err("the session has neither a source file nor a take".into()),
    };
    let names: Vec<String> = take.tracks.iter().map(|t| t.name.clone()).collect();
    if take.frames() != header.frames || names != header.tracks {
        return Err(format!(
            "the take now has {} frames and {} tracks where the session was made on {} and {}: it no longer fits",
            take.frames(),
            names.len(),
            header.frames,
            header.tracks.len()
        ));
    }
    let (frames, tracks) = (take.frames(), take.tracks.len());
    let nrem = r.u32()?;
    let removed: Vec<Gap> = (0..nrem).map(|_| r.gap(frames, tracks)).collect::<Result<_, _>>()?;
    let mut doc = match header.simulated {
        Some((protocol, seed)) => {
            let truth = take.clone();
            for g in &removed {
                take.tracks[g.track].valid[g.start..g.end()].iter_mut().for_each(|v| *v = false);
            }
            Document::open_with_truth(take, truth, Simulated { protocol, seed, removed })
        }
        None => Document::open(take),
    };
    doc.source = source;
    let np = r.u32()?;
    let preview: Vec<GapFill> = (0..np).map(|_| r.fill(frames, tracks)).collect::<Result<_, _>>()?;
    let choices = r.choices(frames, tracks)?;
    let nu = r.u32()?;
    for _ in 0..nu {
        let e = r.edit(frames, tracks, with_choices)?;
        replay(&mut doc, e);
    }
    let nr = r.u32()?;
    let redo = (0..nr).map(|_| r.edit(frames, tracks, with_choices)).collect::<Result<Vec<_>, _>>()?;
    if r.at != bytes.len() {
        return Err(format!("{} bytes after the end of the session (a damaged file)", bytes.len() - r.at));
    }
    doc.preview = preview;
    doc.preview_method = header.preview_method;
    doc.preview_choices = choices;
    // redo: re-applied newest-undone first, then undone again, to rebuild their before-states
    let k = redo.len();
    for e in redo.into_iter().rev() {
        replay(&mut doc, e);
    }
    for _ in 0..k {
        doc.undo();
    }
    doc.dirty = false;
    Ok(Loaded { doc, notes })
}

/// Save now, on this thread.
pub fn save(path: &Path, doc: &Document) -> Result<(), IoError> {
    let bytes = encode(doc).map_err(|m| IoError::new(path, m))?;
    write_file(path, &bytes)
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| IoError::new(path, format!("cannot create folder: {e}")))?;
    }
    write_atomic(path, bytes)
}

/// Take a [`Snapshot`] here, then encode and write it on a background
/// thread: the returned handle says how the write went.
pub fn save_in_background(
    path: &Path,
    doc: &Document,
) -> Result<std::thread::JoinHandle<Result<(), IoError>>, IoError> {
    let snapshot = Snapshot::of(doc).map_err(|m| IoError::new(path, m))?;
    let path = path.to_path_buf();
    Ok(std::thread::spawn(move || {
        let bytes = snapshot.encode().map_err(|m| IoError::new(&path, m))?;
        write_file(&path, &bytes)
    }))
}

fn recent_path() -> PathBuf {
    data_dir().join("recent.json")
}

/// Recently opened files, newest first.
pub fn recent() -> Vec<PathBuf> {
    std::fs::read(recent_path()).ok().and_then(|b| serde_json::from_slice::<Vec<PathBuf>>(&b).ok()).unwrap_or_default()
}

pub fn remember(path: &Path) {
    let mut r = recent();
    let abs = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    r.retain(|p| p != &abs);
    r.insert(0, abs);
    r.truncate(10);
    if let Ok(json) = serde_json::to_vec(&r) {
        let _ = std::fs::create_dir_all(data_dir());
        let _ = write_atomic(&recent_path(), &json);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damaged_sessions_are_errors_not_panics() {
        assert!(decode(b"hello").is_err());
        let mut b = MAGIC.to_vec();
        b.extend(2u32.to_le_bytes());
        b.extend(1000u32.to_le_bytes());
        let e = decode(&b).err().unwrap();
        assert!(e.contains("damaged"), "{e}");
        for cut in [21, 30, 40] {
            let mut c = b.clone();
            c.truncate(cut.min(c.len()));
            assert!(decode(&c).is_err());
        }
    }
}
