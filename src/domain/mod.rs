//! The domain: takes, skeletons, gaps and kinematics. No GUI in here: the CLI,
//! the tests and the benchmarks use it headless.

/// An error type that is one message (which says what it concerns), shown as it is.
macro_rules! message_error {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Debug, Clone, PartialEq)]
        pub struct $name(pub String);

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(&self.0)
            }
        }

        impl std::error::Error for $name {}
    };
}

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
pub use take::{
    C3dKept, C3dParam, FillRecord, Format, InvalidTake, LengthUnit, OutputKind, Provenance, Take, Track, TrackKind,
};
