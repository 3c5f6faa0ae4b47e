//! The networked virtual environment (Capin & Thalmann §5): every participant's client sends its
//! coded BAPs to a relay, which passes them to the other participants of its room.
//!
//! * [`viewer`]: the hook through which `fba serve` gives the relay its browser viewer (static
//!   files, a body per participant, a binary pose record per frame) without the relay knowing
//!   about skeletons (ARCHITECTURE.md, rules of direction).

pub mod viewer;
