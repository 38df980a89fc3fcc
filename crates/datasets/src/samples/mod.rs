//! Embedded sample data sets.
