//! Fisheye test pairs (SPEC §6, §9).
