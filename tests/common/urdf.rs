//! Edited copies of the built-in URDF, as a user makes them: text replaced where the user would type.

use rbrps::model::BUILTIN_URDF;
use std::path::{Path, PathBuf};

/// `text` with `from` replaced by `to`; `from` must occur exactly once (the edit hits what it means to).
pub fn replaced_once(text: &str, from: &str, to: &str) -> String {
    assert_eq!(text.matches(from).count(), 1, "the edited text '{from}' must occur once");
    text.replacen(from, to, 1)
}

/// The built-in URDF with `from` replaced by `to` (exactly once).
pub fn edited(from: &str, to: &str) -> String {
    replaced_once(BUILTIN_URDF, from, to)
}

/// `text` with the first `<tag …/>` element inside `<joint name="joint">` replaced by `element`.
pub fn with_joint_element(text: &str, joint: &str, tag: &str, element: &str) -> String {
    let at = text.find(&format!("<joint name=\"{joint}\"")).unwrap_or_else(|| panic!("no joint {joint}"));
    let end = at + text[at..].find("</joint>").expect("the joint is closed");
    let start =
        at + text[at..end].find(&format!("<{tag} ")).unwrap_or_else(|| panic!("{joint} has no <{tag}>"));
    let stop = start + text[start..].find("/>").expect("an empty element") + 2;
    format!("{}{element}{}", &text[..start], &text[stop..])
}

/// The built-in URDF with the stroke of leg `leg` (1-based) set to `lower..upper` metres.
pub fn with_stroke(text: &str, leg: usize, lower: f64, upper: f64) -> String {
    let limit = format!(r#"<limit lower="{lower}" upper="{upper}" effort="40" velocity="0.020"/>"#);
    with_joint_element(text, &format!("leg{leg}_slide"), "limit", &limit)
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write the URDF");
    path
}
