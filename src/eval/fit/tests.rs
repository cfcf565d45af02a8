//! Unit tests of the fit's options and parameter addressing; recovery of known
//! parameters is in tests/it/fitting.rs.
