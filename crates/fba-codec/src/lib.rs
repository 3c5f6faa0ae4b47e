//! fba codec
