//! The domain: takes, skeletons, gaps and kinematics. No GUI in here: the CLI,
//! the tests and the benchmarks use it headless.

pub mod corrupt;
pub mod detect;
pub mod gaps;
pub mod ik;
pub mod linalg;
pub mod markers;
pub mod skeleton;
pub mod solve;
pub mod take;

pub use gaps::{Gap, GapStats, find_gaps, mask_gaps};
pub use skeleton::Skeleton;
pub use take::{FillRecord, Format, InvalidTake, LengthUnit, OutputKind, Provenance, Take, Track, TrackKind};
