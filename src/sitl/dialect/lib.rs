//! The morphwing MAVLink dialect: common.xml plus the morph-state message
//! (id 25000) and the simulator commands (44000–44001), generated from
//! `morphwing.xml` by mavlink-bindgen in build.rs.
//!
//! The XML files are compiled in so that the binary can print or write them
//! (`morphwing dialect`) for clients that generate their own bindings
//! (pymavlink's mavgen, MAVSDK's `MavlinkDirect.load_custom_xml`).

include!(concat!(env!("OUT_DIR"), "/dialect_mod.rs"));

pub use morphwing::MavMessage;

/// The dialect's own XML (includes common.xml).
pub const MORPHWING_XML: &str = include_str!("morphwing.xml");
/// The included definitions, as shipped with mavlink-bindgen 0.21.
pub const INCLUDED_XML: [(&str, &str); 3] = [
    ("common.xml", include_str!("common.xml")),
    ("standard.xml", include_str!("standard.xml")),
    ("minimal.xml", include_str!("minimal.xml")),
];

/// The dialect without its `<include>` line: only the morphwing enums,
/// commands and messages, for loaders that take one self-contained file
/// (MAVSDK's `MavlinkDirect.load_custom_xml`).
pub fn standalone_xml() -> String {
    MORPHWING_XML
        .lines()
        .filter(|l| !l.trim_start().starts_with("<include>"))
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

/// Write the dialect and its includes into `dir` (created if needed);
/// returns the path of `morphwing.xml`.
pub fn write_to(dir: &std::path::Path) -> std::io::Result<std::path::PathBuf> {
    std::fs::create_dir_all(dir)?;
    let main = dir.join("morphwing.xml");
    std::fs::write(&main, MORPHWING_XML)?;
    for (name, text) in INCLUDED_XML {
        std::fs::write(dir.join(name), text)?;
    }
    Ok(main)
}
