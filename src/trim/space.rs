//! Trim-space maps (stub).
#![allow(missing_docs)]
pub struct GridSpec;
pub struct MapPoint;
pub struct TrimSpaceMap;
pub fn map_trim_space() {}
pub fn map_pitch_plane() {}
pub fn sweep_speeds() {}
