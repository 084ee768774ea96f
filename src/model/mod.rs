//! The RGN-TPR model: network ([`rgn_tpr`]), body parts ([`parts`]),
//! training data ([`data`]), training ([`train`]) and the fill ([`fill`]).

pub mod adapt;
pub mod bench;
pub mod data;
pub mod fill;
pub mod ops;
pub mod parts;
pub mod plot;
pub mod rgn_tpr;
pub mod train;

use rgn_tpr::{Config, PartLayout};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What a trained model needs besides its weights.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ModelMeta {
    pub config: Config,
    pub layout: PartLayout,
    /// The track layout the weights fit (CMU/HDM05: 31 bone names).
    pub track_names: Vec<String>,
    pub canonical_rate: f64,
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
