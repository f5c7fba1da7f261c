//! The well-formedness checks every XML file read here passes first (model descriptions, SSDs,
//! `.ssv`, `.ssm`), so that a reference the parser cannot resolve is reported as what it is,
//! where it is, instead of surfacing later as a missing attribute ("has no name") or a value
//! silently dropped.
//!
//! XML 1.0 (<https://www.w3.org/TR/xml/>): a document declares its encoding (this reader takes
//! UTF-8 only, section 4.3.3); its characters are `Char` (section 2.2: no NUL, no C0 control but
//! tab, line feed and carriage return); the entity references it may use without a DTD are the
//! five predefined ones and character references to a `Char` (sections 4.1 and 4.6). Entities
//! declared in a DOCTYPE are not expanded by this reader (no entity expansion bombs, no external
//! entities): a reference to one is an undefined entity.

use quick_xml::Reader;
use quick_xml::events::Event;

/// `s` as the text of an attribute value (or of an element): the markup characters and the
/// quote as references, a line break as `&#10;` (so that it survives the normalization of
/// attribute values, XML 1.0 section 3.3.3).
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\n' => out.push_str("&#10;"),
            c => out.push(c),
        }
    }
    out
}

/// 1-based line and column (in characters) of byte `pos` of `text`.
pub fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let mut pos = pos.min(text.len());
    while !text.is_char_boundary(pos) {
        pos -= 1;
    }
    let before = &text[..pos];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// XML 1.0 `Char` (section 2.2).
fn xml_char(c: char) -> bool {
    matches!(c, '\t' | '\n' | '\r' | '\u{20}'..='\u{D7FF}' | '\u{E000}'..='\u{FFFD}' | '\u{10000}'..='\u{10FFFF}')
}

/// Checks one reference `&name;` (`name` without `&` and `;`).
fn check_reference(name: &str) -> Result<(), String> {
    if matches!(name, "lt" | "gt" | "amp" | "apos" | "quot") {
        return Ok(());
    }
    let Some(num) = name.strip_prefix('#') else {
        return Err(format!("undefined XML entity '&{name};' (only &lt; &gt; &amp; &apos; &quot; and character references are read; entities declared in a DOCTYPE are not expanded)"));
    };
    let code = match num.strip_prefix('x') {
        Some(hex) if !hex.is_empty() && hex.bytes().all(|b| b.is_ascii_hexdigit()) => u32::from_str_radix(hex, 16).ok(),
        None if !num.is_empty() && num.bytes().all(|b| b.is_ascii_digit()) => num.parse::<u32>().ok(),
        _ => None,
    };
    match code.and_then(char::from_u32) {
        Some(c) if xml_char(c) => Ok(()),
        Some(_) | None => Err(format!("the character reference '&{name};' is not a character XML allows")),
    }
}

/// Checks every reference in `raw` (an attribute value or text as written, starting at byte
/// `at` of `doc`).
fn check_references(doc: &str, raw: &[u8], at: usize) -> Result<(), String> {
    let mut i = 0;
    while let Some(amp) = raw[i..].iter().position(|&b| b == b'&') {
        let start = i + amp;
        let here = |m: String| {
            let (l, c) = line_col(doc, at + start);
            format!("{m} at line {l}:{c}")
        };
        let Some(len) = raw[start + 1..].iter().position(|&b| b == b';') else {
            return Err(here("an '&' that begins no reference (write it as &amp;)".into()));
        };
        let name = String::from_utf8_lossy(&raw[start + 1..start + 1 + len]);
        check_reference(&name).map_err(here)?;
        i = start + len + 2;
    }
    Ok(())
}

/// The byte offset of `part` in `doc`, where `part` is a slice of it (else 0).
fn offset_in(doc: &str, part: &[u8]) -> usize {
    let (d, p) = (doc.as_ptr() as usize, part.as_ptr() as usize);
    if p >= d && p <= d + doc.len() { p - d } else { 0 }
}

/// Checks that `doc` is well-formed XML in UTF-8 whose every character and reference is one
/// XML allows; the first problem, with its line and column.
pub fn check_document(doc: &str) -> Result<(), String> {
    // In UTF-8 text the characters XML does not allow are the C0 controls but tab, line feed
    // and carriage return, and U+FFFE, U+FFFF (EF BF BE, EF BF BF): found byte by byte.
    let bytes = doc.as_bytes();
    let bad = bytes.iter().enumerate().position(|(i, &b)| {
        (b < 0x20 && !matches!(b, b'\t' | b'\n' | b'\r')) || (b == 0xEF && bytes.get(i + 1) == Some(&0xBF) && matches!(bytes.get(i + 2), Some(0xBE | 0xBF)))
    });
    if let Some(c) = bad.and_then(|pos| doc.get(pos..).and_then(|t| t.chars().next()).map(|c| (pos, c))).filter(|&(_, c)| !xml_char(c)) {
        let (l, col) = line_col(doc, c.0);
        return Err(format!("the character U+{:04X} is not allowed in XML, at line {l}:{col}", u32::from(c.1)));
    }
    let mut reader = Reader::from_str(doc);
    loop {
        let before = reader.buffer_position() as usize;
        let ev = reader.read_event().map_err(|e| {
            let (l, c) = line_col(doc, reader.error_position() as usize);
            format!("XML error at line {l}:{c}: {e}")
        })?;
        match ev {
            Event::Eof => return Ok(()),
            Event::Decl(d) => {
                if let Some(Ok(enc)) = d.encoding() {
                    let enc = String::from_utf8_lossy(&enc).into_owned();
                    if !enc.eq_ignore_ascii_case("utf-8") {
                        let (l, c) = line_col(doc, before);
                        return Err(format!("the document declares the encoding '{enc}' at line {l}:{c}; only UTF-8 is read"));
                    }
                }
            }
            Event::Start(e) | Event::Empty(e) => {
                for a in e.attributes() {
                    let a = a.map_err(|x| {
                        let (l, c) = line_col(doc, before);
                        format!("XML error in the element at line {l}:{c}: {x}")
                    })?;
                    check_references(doc, &a.value, offset_in(doc, &a.value))?;
                }
            }
            Event::Text(t) => check_references(doc, &t, offset_in(doc, &t))?,
            Event::GeneralRef(r) => {
                let name = String::from_utf8_lossy(&r).into_owned();
                check_reference(&name).map_err(|m| {
                    let (l, c) = line_col(doc, offset_in(doc, &r).saturating_sub(1));
                    format!("{m} at line {l}:{c}")
                })?;
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn references_are_named_with_their_place() {
        assert_eq!(check_document("<a x=\"&lt;&#x41;&#65;\">&amp;&#10;</a>"), Ok(()));
        let e = check_document("<a>\n  <b name=\"x&lol9;\"/></a>").unwrap_err();
        assert!(e.starts_with("undefined XML entity '&lol9;'") && e.ends_with("at line 2:13"), "{e}");
        let e = check_document("<a>\n<b>&xxe;</b></a>").unwrap_err();
        assert!(e.starts_with("undefined XML entity '&xxe;'") && e.ends_with("at line 2:4"), "{e}");
        assert_eq!(check_document("<a n=\"&#0;\"/>").unwrap_err(), "the character reference '&#0;' is not a character XML allows at line 1:7");
        assert_eq!(check_document("<a n=\"\u{1}\"/>").unwrap_err(), "the character U+0001 is not allowed in XML, at line 1:7");
        assert!(check_document("<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?><a/>").unwrap_err().contains("'ISO-8859-1'"));
        assert!(check_document("<a x=\"1\" x=\"2\"/>").unwrap_err().starts_with("XML error in the element at line 1:1"));
        assert_eq!(line_col("ab\ncdé\nf", 7), (2, 4));
        assert_eq!(check_document("<a>\u{FFFF}</a>").unwrap_err(), "the character U+FFFF is not allowed in XML, at line 1:4");
        assert_eq!(check_document("<a>\u{FFFD}\u{85}\t</a>"), Ok(()));
    }
}
