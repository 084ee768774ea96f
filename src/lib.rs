//! Gapless: motion-capture gap filling.
//!
//! Layers, from the bottom: [`domain`] (takes, skeletons, gaps), [`io`]
//! (readers and writers), [`fill`] (classical fills), [`model`] (RGN-TPR), [`methods`] (every fill by name, above both), [`render`] (wgpu, no UI knowledge) and [`app`] (the egui editor).

pub mod alloc;
pub mod app;
pub mod cli;
pub mod domain;
pub mod eval;
pub mod fill;
pub mod io;
pub mod methods;
pub mod model;
pub mod render;

/// The bundled sample takes (real data, see `assets/samples/README.md`).
pub mod samples {
    use std::path::PathBuf;

    pub fn dir() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/samples")
    }

    /// A c3d.org Sample26 capture with real occlusion gaps.
    pub fn c3d() -> PathBuf {
        dir().join("Walking_Hybrid_1_2.c3d")
    }

    /// A treadmill walk from another lab, in Motek's HBM2 marker set, with Vicon
    /// Plug-in Gait's outputs (gaitalytics' test file).
    pub fn treadmill() -> PathBuf {
        dir().join("treadmill_events.c3d")
    }

    /// A CMU take (subject 02, walk, 343 frames).
    pub fn cmu_amc() -> PathBuf {
        dir().join("02_01.amc")
    }
}
