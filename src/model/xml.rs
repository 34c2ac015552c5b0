//! The shape of a URDF's XML, checked before any parser sees it: the parsers rbrps hands the text to
//! (urdf-rs's serde deserialiser, roxmltree) recurse per nesting level, so a file with 20,000 nested
//! elements would overflow the stack. A linear scan of the tags bounds the nesting depth and the element
//! count, and refuses a document type declaration (whose entities could expand without limit). Real URDFs
//! nest five or six levels deep.

/// Deepest element nesting accepted.
pub const MAX_DEPTH: usize = 100;
/// Most elements accepted (the built-in robot has about 200).
pub const MAX_ELEMENTS: usize = 100_000;

/// `Err` with what is wrong when the text nests deeper than [`MAX_DEPTH`], has more than [`MAX_ELEMENTS`]
/// elements, or declares a document type. Malformed tags are left to the parsers to report.
pub fn check_shape(text: &str) -> Result<(), String> {
    let b = text.as_bytes();
    let (mut i, mut depth, mut elements) = (0usize, 0usize, 0usize);
    while let Some(off) = b[i..].iter().position(|&c| c == b'<') {
        i += off;
        let rest = &b[i..];
        let skip_to = |end: &[u8]| find(rest, end).map_or(rest.len(), |k| k + end.len());
        if rest.starts_with(b"<!--") {
            i += skip_to(b"-->");
        } else if rest.starts_with(b"<![CDATA[") {
            i += skip_to(b"]]>");
        } else if rest.starts_with(b"<?") {
            i += skip_to(b"?>");
        } else if rest.starts_with(b"<!") {
            return Err("it declares a document type (<!DOCTYPE …>), which URDF does not use".into());
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            i += skip_to(b">");
        } else {
            let end = tag_end(rest);
            elements += 1;
            if elements > MAX_ELEMENTS {
                return Err(format!("it has more than {MAX_ELEMENTS} elements"));
            }
            if rest[..end].last() != Some(&b'/') {
                depth += 1;
                if depth > MAX_DEPTH {
                    return Err(format!("its elements nest more than {MAX_DEPTH} levels deep"));
                }
            }
            i += (end + 1).min(rest.len());
        }
    }
    Ok(())
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// The index of the `>` that ends the start tag at `tag[0] == b'<'` (quotes in attribute values may hold
/// `>`), or the length when it is not closed.
fn tag_end(tag: &[u8]) -> usize {
    let mut quote = None;
    for (k, &c) in tag.iter().enumerate().skip(1) {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == b'"' || c == b'\'' => quote = Some(c),
            None if c == b'>' => return k,
            None => {}
        }
    }
    tag.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_count_and_doctype_are_bounded() {
        let nested = |n: usize| format!("<robot>{}{}</robot>", "<a>".repeat(n), "</a>".repeat(n));
        assert!(check_shape(&nested(MAX_DEPTH - 1)).is_ok());
        assert!(check_shape(&nested(MAX_DEPTH)).unwrap_err().contains("nest more than"));
        let flat = format!("<robot>{}</robot>", "<a/>".repeat(MAX_ELEMENTS));
        assert!(check_shape(&flat).unwrap_err().contains("more than 100000 elements"));
        // Self-closing elements, comments, CDATA and quoted '>' do not nest.
        let ok = format!("<robot><!-- <a> --><![CDATA[<b>]]>{}<c x='>'/></robot>", "<a/>".repeat(500));
        assert!(check_shape(&ok).is_ok());
        let dtd = "<!DOCTYPE r [<!ENTITY a \"aaaa\">]><robot>&a;</robot>";
        assert!(check_shape(dtd).unwrap_err().contains("document type"));
        assert!(check_shape(crate::model::BUILTIN_URDF).is_ok());
    }
}
