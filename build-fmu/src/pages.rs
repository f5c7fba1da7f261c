//! An FMU's page in the book (`docs/fmus/<modelIdentifier>.md`): the model description's
//! header and variable tables ([`package::variable_sections`], the rows of the archive's
//! `documentation/index.html`) around the crate's hand-written fragment (its equations and
//! sources, the HTML the archive ships), so that the page, the archive and the description
//! cannot disagree. A test keeps the committed pages current (`FMI_BLESS=1` rewrites them).

use crate::package::{self, Row};
use fmi_model_description::ModelDescription;
use std::fmt::Write as _;

/// The page of the FMU that `md` describes, `fragment` its hand-written documentation and
/// `origin` a sentence saying where both come from.
pub fn markdown(md: &ModelDescription, fragment: &str, origin: &str) -> String {
    let id = md.model_identifier().unwrap_or(&md.model_name);
    let mut page = format!("# {}\n\n{}\n\n", cell(&md.model_name), cell(md.description.as_deref().unwrap_or("")));
    let _ = write!(
        page,
        "`{id}.fmu`: FMI Co-Simulation, GUID `{}`, version {}. {origin}\n\n",
        md.guid,
        cell(md.version.as_deref().unwrap_or(""))
    );
    let sections = package::variable_sections(md);
    let links: Vec<String> = sections.iter().map(|(title, rows)| format!("[{title}](#{}) ({})", anchor(title), rows.len())).collect();
    let _ = write!(page, "Variables: {}.\n\n", links.join(", "));
    // The fragment is HTML: as one raw block (a <div>), Markdown leaves it as the archive has it.
    let _ = write!(page, "<div class=\"fmu-documentation\">\n{}\n</div>\n", fragment.trim());
    for (title, rows) in sections {
        let _ = write!(
            page,
            "\n## {title}\n\n| name | vr | variability | type | unit | start | min | max | description and source |\n\
             |---|---|---|---|---|---|---|---|---|\n"
        );
        for Row { name, value_reference, variability, var_type, unit, start, min, max, description } in rows {
            let _ = writeln!(
                page,
                "| `{name}` | {value_reference} | {variability} | {var_type} | {} | {} | {min} | {max} | {} |",
                cell(&unit),
                cell(&start),
                cell(&description)
            );
        }
    }
    page
}

/// Text for a Markdown table cell: HTML's special characters, the table's `|` and Markdown's
/// emphasis and escape characters taken literally.
fn cell(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '|' | '*' | '_' | '\\' | '`' | '[' | ']' => {
                out.push('\\');
                out.push(c);
            }
            '\n' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// The anchor MkDocs gives a heading: lower case, spaces as dashes.
fn anchor(heading: &str) -> String {
    heading.to_lowercase().replace(' ', "-")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;
    use std::path::Path;

    /// The FMUs of this workspace that have a page: the model identifier and the package. A
    /// new FMU crate (`rules = "hev"`) or committed description fails the test until added.
    const PAGES: [(&str, &str); 5] = [
        ("Battery", "battery-fmu"),
        ("Controller", "controller-fmu"),
        ("Driveline", "driveline-fmu"),
        ("ElectricMachine", "electric-machine-fmu"),
        ("Engine", "engine-fmu"),
    ];

    /// `docs/fmus/<Name>.md` is what the committed `modelDescription/<Name>.xml` (itself kept
    /// equal to the declaration by each crate's `committed_model_description_is_current`) and
    /// the crate's `doc.html` generate (`FMI_BLESS=1 cargo test -p build-fmu
    /// committed_fmu_pages_are_current` rewrites them); every FMU crate and every committed
    /// description has one.
    #[test]
    fn committed_fmu_pages_are_current() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
        let (crates, _) = crate::cargo::select(Some(&root.join("Cargo.toml")), &[]).unwrap();
        let hev: BTreeSet<&str> = crates.iter().filter(|c| c.fmu.rules.as_deref() == Some("hev")).map(|c| c.package.as_str()).collect();
        assert_eq!(hev, PAGES.iter().map(|p| p.1).collect(), "the FMU crates are not those of PAGES");
        let committed: BTreeSet<String> = std::fs::read_dir(root.join("modelDescription"))
            .unwrap()
            .map(|e| e.unwrap().path().file_stem().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(committed, PAGES.iter().map(|p| p.0.to_owned()).collect(), "the committed descriptions are not those of PAGES");
        let mut stale = Vec::new();
        for (id, package) in PAGES {
            let c = crates.iter().find(|c| c.package == package).unwrap();
            let xml_path = root.join(format!("modelDescription/{id}.xml"));
            let md = ModelDescription::parse(&std::fs::read_to_string(&xml_path).unwrap(), &xml_path.display().to_string()).unwrap();
            let crate_dir = c.dir.strip_prefix(root).unwrap().display().to_string();
            let origin = format!(
                "Generated from `modelDescription/{id}.xml` (the model's Rust declaration, `{crate_dir}/src/variables.rs`) \
                 and `{crate_dir}/doc.html`, as the archive's `documentation/index.html` is."
            );
            let page = markdown(&md, &crate::documentation_fragment(c).unwrap(), &origin);
            let path = root.join(format!("docs/fmus/{id}.md"));
            if let Err(e) = fmi_glue::describe::committed_text_is_current(&path.display().to_string(), &page, &format!("modelDescription/{id}.xml with {crate_dir}/doc.html")) {
                stale.push(e);
            }
        }
        assert!(stale.is_empty(), "{stale:#?}");
    }

    /// A description's Markdown and HTML characters are taken literally in a cell.
    #[test]
    fn a_cell_escapes_what_markdown_or_html_would_read() {
        assert_eq!(cell("a|b *c* d_e <f> & [g] `h` \\"), "a\\|b \\*c\\* d\\_e &lt;f&gt; &amp; \\[g\\] \\`h\\` \\\\");
    }
}
