//! fba formats
