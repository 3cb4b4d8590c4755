//! Soiling.
