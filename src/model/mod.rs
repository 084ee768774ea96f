//! The RGN-TPR model: network ([`rgn_tpr`]), body parts ([`parts`]),
//! training data ([`data`]), training ([`train`]) and the fill ([`fill`]).

pub mod adapt;
pub mod bench;
pub mod data;
pub mod fill;
pub mod ops;
pub mod parts;
pub mod plot;
pub mod products;
pub mod rgn_tpr;
pub mod seeded_init;
pub mod train;

use rgn_tpr::{Config, PartLayout};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// A model that cannot be loaded, trained or plotted, or a take it does not
/// fit: the file concerned where there is one, and what went wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelError {
    pub file: Option<PathBuf>,
    pub msg: String,
}

impl ModelError {
    pub fn new(file: &Path, msg: impl Into<String>) -> ModelError {
        ModelError { file: Some(file.to_path_buf()), msg: msg.into() }
    }

    /// An error whose message already says what it concerns (a layout, a take).
    pub fn plain(msg: impl Into<String>) -> ModelError {
        ModelError { file: None, msg: msg.into() }
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.file {
            Some(p) => write!(f, "{}: {}", p.display(), self.msg),
            None => write!(f, "{}", self.msg),
        }
    }
}

impl std::error::Error for ModelError {}

impl From<ModelError> for crate::fill::FillError {
    fn from(e: ModelError) -> Self {
        crate::fill::FillError::Failed(e.to_string())
    }
}

/// What a trained model needs besides its weights.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ModelMeta {
    pub config: Config,
    pub layout: PartLayout,
    /// The track layout the weights fit (CMU/HDM05: 31 bone names).
    pub track_names: Vec<String>,
    pub canonical_rate: f64,
    /// How the fill uses the network (absent in older metadata: the defaults,
    /// which keep the 3-frame threshold those folders were measured with).
    #[serde(default)]
    pub fill: FillSettings,
}

impl ModelMeta {
    /// A model folder's `rgn_tpr.json`; an error names the file.
    pub fn load(dir: &Path) -> Result<ModelMeta, ModelError> {
        let path = ModelFiles::in_dir(dir).meta;
        let text = std::fs::read_to_string(&path).map_err(|e| {
            ModelError::new(&path, format!("cannot read model metadata ({e}); train one with `gapless train`"))
        })?;
        serde_json::from_str(&text).map_err(|e| ModelError::new(&path, format!("corrupt model metadata: {e}")))
    }
}

/// Inference choices of a model folder, made on training takes
/// (`gapless eval --training`), never on the held-out ones. A method name can
/// override them for experiments: `rgn-tpr:short=8+mirror+bones`
/// ([`crate::methods`] parses them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FillSettings {
    /// Gaps of up to this many native frames go to linear interpolation.
    #[serde(default = "default_short_gap")]
    pub short_gap: usize,
    /// Average the estimate with that of the left/right-mirrored take.
    #[serde(default)]
    pub mirror_average: bool,
    /// Move the filled samples so that bone lengths match the take's own.
    #[serde(default)]
    pub project_bones: bool,
    /// In that projection, share a bone's correction between two filled ends
    /// by their distances to what was seen ([`crate::fill::bones::Share::ByDistance`])
    /// rather than half each (docs/bones_weighted_notes.md).
    #[serde(default = "default_weighted_bones")]
    pub weighted_bones: bool,
    /// Weight of the take's own seeded-PCA fill averaged into the network's
    /// estimate of each long gap (0 = the network alone).
    #[serde(default)]
    pub pca_weight: f64,
    /// Average the estimates of the take turned about the vertical by
    /// 360°/turns at a time (1 = the take as it stands; docs/lopo_turns_notes.md).
    #[serde(default = "default_turns")]
    pub turns: usize,
    /// Another model folder of the same configuration and layout whose
    /// estimate of every window is averaged with this one's, before the rest
    /// of the fill (docs/lopo_ensemble_notes.md). In a folder's metadata a
    /// relative path is relative to that folder; in a method name
    /// (`with=DIR`), to where the command runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub with: Option<PathBuf>,
    /// Seed that seeded-PCA fill with the network's own estimate of every
    /// long gap instead of straight lines, every marker a neighbour
    /// (docs/plus_net_seeds_notes.md).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub net_seeds: bool,
}

/// Adopted on people held out of training (docs/bones_weighted_notes.md);
/// a model folder's metadata written before has no such field and gets it.
fn default_weighted_bones() -> bool {
    crate::fill::bones::WEIGHTED_BY_DEFAULT
}

fn default_turns() -> usize {
    1
}

fn default_short_gap() -> usize {
    3
}

impl Default for FillSettings {
    fn default() -> Self {
        FillSettings {
            short_gap: default_short_gap(),
            mirror_average: false,
            project_bones: false,
            weighted_bones: default_weighted_bones(),
            pca_weight: 0.0,
            turns: default_turns(),
            with: None,
            net_seeds: false,
        }
    }
}

impl FillSettings {
    /// Whether `net_seeds` acts: only for a seeded-PCA share between 0 and 1
    /// (at 1 seeded PCA fills alone) and without the prior input (whose PCA
    /// fill is the network's input, made before it).
    pub fn seeds_pca_from_network(&self, prior_input: bool) -> bool {
        self.net_seeds && self.pca_weight > 0.0 && self.pca_weight < 1.0 && !prior_input
    }

    /// What `gapless train` writes into a new model folder, chosen on the
    /// training takes (docs/fill_settings.md): gaps of up to 16 native frames
    /// (0.13 s at 120 Hz) go to interpolation for both networks, where it
    /// was at least as good as either; the variant adds bone projection,
    /// averages its estimate with that of the mirrored take (kept once its
    /// 20,000-step network made it 2.7 % better over the ten protocol levels,
    /// past the rule's 2 %) and with the take's seeded-PCA fill at weight
    /// 0.25, chosen on people held out of training (docs/lopo_settings_notes.md).
    pub fn chosen(variant: rgn_tpr::Variant) -> FillSettings {
        FillSettings {
            short_gap: 16,
            mirror_average: variant == rgn_tpr::Variant::Plus,
            project_bones: variant == rgn_tpr::Variant::Plus,
            weighted_bones: default_weighted_bones(),
            pca_weight: if variant == rgn_tpr::Variant::Plus { 0.25 } else { 0.0 },
            turns: default_turns(),
            with: None,
            net_seeds: false,
        }
    }
}

/// The files of a model folder.
pub struct ModelFiles {
    pub weights: PathBuf,
    pub meta: PathBuf,
    pub manifest: PathBuf,
    pub log: PathBuf,
    pub checkpoint: PathBuf,
    pub checkpoint_state: PathBuf,
}

impl ModelFiles {
    pub fn in_dir(dir: &Path) -> ModelFiles {
        ModelFiles {
            weights: dir.join("rgn_tpr.safetensors"),
            meta: dir.join("rgn_tpr.json"),
            manifest: dir.join("manifest.json"),
            log: dir.join("train_log.csv"),
            checkpoint: dir.join("checkpoint.safetensors"),
            checkpoint_state: dir.join("checkpoint.json"),
        }
    }
}

/// Where the shipped weights live: `assets/rgn_tpr` (the paper's network)
/// and `assets/rgn_tpr_plus` (the variant).
pub fn shipped_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/rgn_tpr")
}

pub fn shipped_plus_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/rgn_tpr_plus")
}

/// The variant's weights for a take with part of its layout (a skeleton
/// solved from a marker set): the same recipe trained with marker-set
/// layouts too (`--template-layouts`), chosen for those takes only
/// (docs/template_layouts_notes.md).
pub fn shipped_plus_markers_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/rgn_tpr_plus_markers")
}
