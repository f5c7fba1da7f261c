#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
//! Hostile or broken inputs to the importer and the SSP reader: each is refused with a message
//! that says what is wrong and where, before anything runs. Model descriptions (value
//! references, names, type elements), XML references and encodings (SSD, .ssv, .ssm), archive
//! entries (symbolic links, duplicates, backslashes, their number).

use cosim::ssp;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

mod common;
use common::{probe, ssd, ssp_with, zip_files};

/// Probe's model description, as shipped.
fn probe_md() -> String {
    let mut s = String::new();
    zip::ZipArchive::new(std::fs::File::open(probe()).unwrap()).unwrap().by_name("modelDescription.xml").unwrap().read_to_string(&mut s).unwrap();
    s
}

/// Probe.fmu with its model description replaced.
fn probe_with_md(dir: &Path, md: &str) -> PathBuf {
    let mut so = Vec::new();
    zip::ZipArchive::new(std::fs::File::open(probe()).unwrap()).unwrap().by_name("binaries/linux64/Probe.so").unwrap().read_to_end(&mut so).unwrap();
    let p = dir.join("Edited.fmu");
    zip_files(&p, &[("modelDescription.xml", md.as_bytes().to_vec()), ("binaries/linux64/Probe.so", so)]);
    p
}

fn open_error(fmu: &Path) -> String {
    match cosim::Fmu::open_as(fmu, Path::new("sys.ssp/resources/Probe.fmu")) {
        Ok(_) => panic!("{} was opened", fmu.display()),
        Err(e) => e.to_string(),
    }
}

/// FMI 2.0, 2.2.7: value references identify a variable's value per base type; two variables of
/// one base type with one value reference are aliases (always the same value), which may not
/// both have a start value; names are unique; a variable has exactly one type element.
#[test]
fn model_descriptions_with_clashing_value_references_or_names_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let md = probe_md();
    let time_s = r#"<ScalarVariable name="time_s" valueReference="4""#;
    let cases: Vec<(String, &str)> = vec![
        // an output with another output's value reference and another unit: the time as y
        (md.replace(time_s, r#"<ScalarVariable name="time_s" valueReference="1""#), "value reference 1 of the Real 'time_s' is also that of 'y': aliases of one value, but declared in different units ('s' and none)"),
        // two parameters of one value reference, both with start values
        (md.replace(r#"name="stop_at" valueReference="3""#, r#"name="stop_at" valueReference="2""#), "value reference 2 of the Real 'stop_at' is also that of 'gain': aliases of one value, and both have a start value"),
        (md.replace(time_s, r#"<ScalarVariable name="y" valueReference="4""#), "two variables are named 'y'"),
        (md.replace(r#"description="input"><Real start="0"/></ScalarVariable>"#, r#"description="input"></ScalarVariable>"#), "variable 'x' has no type element (Real, Integer, Boolean, String or Enumeration)"),
        (md.replace(r#"description="gain"><Real start="1"/>"#, r#"description="gain"><Real start="1"/><Integer start="1"/>"#), "variable 'gain' has 2 type elements (Real and Integer), one is allowed"),
        (md.replace(r#"description="gain"><Real start="1"/>"#, r#"description="gain"><Real start="1"/><Real start="2"/>"#), "modelDescription.xml: variable 'gain' (line 21) has 2 type elements (Real and Real), one is allowed"),
    ];
    for (text, expected) in cases {
        let e = open_error(&probe_with_md(tmp.path(), &text));
        assert!(e.starts_with("sys.ssp/resources/Probe.fmu: ") && e.contains(expected), "expected '{expected}' in: {e}");
    }
    // FMI 2.0, 2.2.7: min <= start <= max, an Enumeration's start one of its items and its
    // declaredType a type of TypeDefinitions; 2.2.8: the ModelStructure's indices name variables
    // (a dependency out of range would make an output read as depending on no input), an
    // Outputs entry an output. Each was accepted, and the run went on with the FMU's own value.
    let gain = r#"description="gain"><Real start="1"/>"#;
    let mode = r#"description="mode"><Enumeration declaredType="Mode" start="1"/>"#;
    let y_deps = r#"<Unknown index="2" dependencies="1" dependenciesKind="dependent"/>"#;
    let values: Vec<(String, &str)> = vec![
        (md.replace(gain, r#"description="gain"><Real start="5" max="1"/>"#), "variable 'gain': start 5 is outside its range [-inf, 1]"),
        (md.replace(gain, r#"description="gain"><Real start="1" min="3" max="2"/>"#), "variable 'gain': min 3 > max 2"),
        (md.replace(gain, r#"description="gain"><Real start="NaN"/>"#), "variable 'gain': start NaN is not a finite number"),
        (md.replace(mode, r#"description="mode"><Enumeration declaredType="Mode" start="7"/>"#), "Enumeration variable 'mode': start 7 is no item of its type"),
        (md.replace(mode, r#"description="mode"><Enumeration declaredType="Nope" start="1"/>"#), "Enumeration variable 'mode': declaredType 'Nope' is no Enumeration in TypeDefinitions"),
        (md.replace(y_deps, r#"<Unknown index="2" dependencies="0 77" dependenciesKind="dependent"/>"#), "ModelStructure/Outputs index 2: dependency 0 out of range"),
        (md.replace(y_deps, r#"<Unknown index="99" dependencies="1" dependenciesKind="dependent"/>"#), "ModelStructure/Outputs: index 99 out of range 1..=21"),
        (md.replace(y_deps, r#"<Unknown index="1" dependencies=""/>"#), "ModelStructure/Outputs index 1 is 'x', which is not an output"),
    ];
    for (text, expected) in values {
        let e = open_error(&probe_with_md(tmp.path(), &text));
        assert!(e.starts_with("sys.ssp/resources/Probe.fmu: modelDescription.xml: ") && e.contains(expected), "expected '{expected}' in: {e}");
    }
    // Legal: the same value reference for different base types, and a Real alias without units
    // and with one start value.
    let legal = md
        .replace(r#"name="count" valueReference="10""#, r#"name="count" valueReference="2""#)
        .replace(r#"</ModelVariables>"#, r#"<ScalarVariable name="y_alias" valueReference="1" causality="local" description="y again"><Real/></ScalarVariable></ModelVariables>"#);
    let fmu = cosim::Fmu::open(&probe_with_md(tmp.path(), &legal)).unwrap();
    assert_eq!(fmu.variable("y_alias"), fmu.variable("y"));
}

/// The SSD, .ssv and .ssm files with an undefined entity (an entity expansion bomb's `&lol9;`,
/// an external entity's `&xxe;`) or a reference to NUL: the reference named, with its file,
/// line and column, never "has no name" or a value dropped.
#[test]
fn undefined_xml_entities_are_named_with_their_place() {
    let tmp = tempfile::tempdir().unwrap();
    let ssv = |name: &str, value: &str| {
        format!(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<ssv:ParameterSet xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\" version=\"1.0\" name=\"p\">\n<ssv:Parameters>\n<ssv:Parameter name=\"{name}\"><ssv:Real value=\"{value}\"/></ssv:Parameter>\n</ssv:Parameters>\n</ssv:ParameterSet>"
        )
    };
    let ssm = "<?xml version=\"1.0\"?>\n<ssm:ParameterMapping xmlns:ssm=\"http://ssp-standard.org/SSP1/SystemStructureParameterMapping\" version=\"1.0\">\n  <ssm:MappingEntry source=\"gain\" target=\"&xxe;\"/>\n</ssm:ParameterMapping>";
    let component = |name: &str, source: &str| format!("<ssd:Elements><ssd:Component name=\"{name}\" source=\"{source}\"/></ssd:Elements>");
    let bound = r#"<ssd:Elements><ssd:Component name="p" source="resources/Probe.fmu"><ssd:ParameterBindings><ssd:ParameterBinding source="resources/p.ssv"><ssd:ParameterMapping source="resources/m.ssm"/></ssd:ParameterBinding></ssd:ParameterBindings></ssd:Component></ssd:Elements>"#;
    let good_ssv = ssv("gain", "2");
    // (ssd, the .ssv, the expected message: file and entity, place)
    let cases: Vec<(String, String, &str, &str)> = vec![
        (ssd(&component("&lol9;", "resources/Probe.fmu")), good_ssv.clone(), "SystemStructure.ssd: undefined XML entity '&lol9;'", "at line 4:36"),
        (ssd(&component("p", "resources/&xxe;")), good_ssv.clone(), "SystemStructure.ssd: undefined XML entity '&xxe;'", "at line 4:57"),
        (ssd(&component("p", "resources/Probe.fmu")).replace(r#"stopTime="0.5""#, r#"stopTime="&#0;""#), good_ssv.clone(), "SystemStructure.ssd: the character reference '&#0;' is not a character XML allows", "at line 6:48"),
        (ssd(bound), ssv("&lol9;", "2"), "resources/p.ssv: undefined XML entity '&lol9;'", "at line 4:22"),
        (ssd(bound), ssv("gain", "&xxe;"), "resources/p.ssv: undefined XML entity '&xxe;'", "at line 4:45"),
        (ssd(bound), good_ssv.clone(), "resources/m.ssm: undefined XML entity '&xxe;'", "at line 3:43"),
    ];
    for (text, ssv, expected, place) in cases {
        let path = ssp_with(tmp.path(), &text, &[("resources/p.ssv", &ssv), ("resources/m.ssm", ssm)]);
        let e = ssp::read_ssp(&path, &tmp.path().join("x")).map(|_| ()).unwrap_err().to_string();
        assert!(e.contains(expected) && e.ends_with(place), "expected '{expected}' {place} in: {e}");
    }
    // an encoding other than UTF-8, named
    let latin = ssd(&component("p", "resources/Probe.fmu")).replace(r#"encoding="UTF-8""#, r#"encoding="ISO-8859-1""#);
    let e = ssp::System::from_ssd(&latin, "t.ssd").unwrap_err().to_string();
    assert_eq!(e, "t.ssd: the document declares the encoding 'ISO-8859-1' at line 1:1; only UTF-8 is read");
    // the model description of an FMU too
    let md = probe_md().replace(r#"name="gain" valueReference"#, r#"name="&lol9;" valueReference"#);
    let e = open_error(&probe_with_md(tmp.path(), &md));
    assert!(e.starts_with("sys.ssp/resources/Probe.fmu: modelDescription.xml: undefined XML entity '&lol9;'") && e.contains("at line 21:27"), "{e}");
}

/// An empty component name would give results columns `.y`: refused, as an empty name of a
/// parameter or a system connector.
#[test]
fn empty_names_are_refused() {
    let component = |name: &str| ssd(&format!("<ssd:Elements><ssd:Component name=\"{name}\" source=\"resources/Probe.fmu\"/></ssd:Elements>"));
    assert_eq!(ssp::System::from_ssd(&component(""), "t.ssd").unwrap_err().to_string(), "t.ssd: a Component has an empty name (at line 4:15)");
    assert_eq!(ssp::System::from_ssd(&component("  "), "t.ssd").unwrap_err().to_string(), "t.ssd: a Component has an empty name (at line 4:15)");
    let connector = ssd("<ssd:Connectors><ssd:Connector name=\"\" kind=\"input\"/></ssd:Connectors><ssd:Elements><ssd:Component name=\"p\" source=\"resources/Probe.fmu\"/></ssd:Elements>");
    assert_eq!(ssp::System::from_ssd(&connector, "t.ssd").unwrap_err().to_string(), "t.ssd: a system Connector has an empty name (at line 4:17)");
}

/// An archive's entries: (name, data, unix mode).
type Entries<'a> = Vec<(&'a str, &'a [u8], u32)>;

/// Writes a zip of `entries` (name, data, unix mode: 0o120777 a symbolic link whose target is
/// the data). A name given twice is written twice (the zip writer refuses that: the second is
/// written under another name of the same length, patched in the file afterwards).
fn zip_raw(dest: &Path, entries: &[(&str, &[u8], u32)]) {
    let mut w = zip::ZipWriter::new(std::fs::File::create(dest).unwrap());
    let mut seen = std::collections::HashSet::new();
    let mut patch = None;
    for (name, data, mode) in entries {
        let name = if seen.insert(*name) {
            name.to_string()
        } else {
            let other = format!("{}~", &name[..name.len() - 1]);
            patch = Some((other.clone(), name.to_string()));
            other
        };
        let name = name.as_str();
        if mode & 0o170000 == 0o120000 {
            w.add_symlink(name, std::str::from_utf8(data).unwrap(), zip::write::SimpleFileOptions::default()).unwrap();
        } else {
            w.start_file(name, zip::write::SimpleFileOptions::default().unix_permissions(*mode)).unwrap();
            w.write_all(data).unwrap();
        }
    }
    w.finish().unwrap();
    if let Some((from, to)) = patch {
        let mut bytes = std::fs::read(dest).unwrap();
        let (from, to) = (from.as_bytes(), to.as_bytes());
        let mut i = 0;
        while let Some(k) = bytes[i..].windows(from.len()).position(|w| w == from) {
            bytes[i + k..i + k + from.len()].copy_from_slice(to);
            i += k + from.len();
        }
        std::fs::write(dest, bytes).unwrap();
    }
}

/// Entries a zip can hold and an unpacked folder cannot (a link out of it, a name twice, a
/// Windows path) are named as such, in FMUs and SSPs; the number of entries is bounded before
/// anything is unpacked.
#[test]
fn archive_entries_that_are_links_duplicates_or_backslashes_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let md = probe_md();
    let mut so = Vec::new();
    zip::ZipArchive::new(std::fs::File::open(probe()).unwrap()).unwrap().by_name("binaries/linux64/Probe.so").unwrap().read_to_end(&mut so).unwrap();
    let (md, so) = (md.as_bytes(), so.as_slice());
    let lib = "binaries/linux64/Probe.so";
    let cases: Vec<(Entries, String)> = vec![
        (vec![("modelDescription.xml", md, 0o644), (lib, b"/usr/lib/x86_64-linux-gnu/libc.so.6", 0o120777)], format!("entry '{lib}' is a symbolic link (to '/usr/lib/x86_64-linux-gnu/libc.so.6')")),
        (vec![("modelDescription.xml", b"/etc/passwd", 0o120777), (lib, so, 0o755)], "entry 'modelDescription.xml' is a symbolic link".into()),
        (vec![("modelDescription.xml", md, 0o644), ("resources", b"/", 0o120777), (lib, so, 0o755)], "entry 'resources' is a symbolic link".into()),
        (vec![("modelDescription.xml", md, 0o644), ("binaries", b"/usr/lib", 0o120777)], "entry 'binaries' is a symbolic link (to '/usr/lib')".into()),
        // a link with entries under it: said to be a link, not a file
        (vec![("modelDescription.xml", md, 0o644), ("binaries", b"/usr/lib", 0o120777), (lib, so, 0o755)], format!("entry 'binaries' is a symbolic link (to '/usr/lib'), and the entry '{lib}' puts it in a folder of that name")),
        (vec![("modelDescription.xml", md, 0o644), (lib, so, 0o755), (lib, b"garbage", 0o755)], format!("entry '{lib}' appears twice")),
        (vec![("modelDescription.xml", md, 0o644), ("binaries\\linux64\\Probe.so", so, 0o755)], "entry 'binaries\\linux64\\Probe.so' uses backslashes (a zip made on Windows?)".into()),
    ];
    for (entries, expected) in cases {
        let p = tmp.path().join("bad.fmu");
        zip_raw(&p, &entries);
        let e = open_error(&p);
        assert!(e.starts_with("sys.ssp/resources/Probe.fmu: ") && e.contains(&expected), "expected '{expected}' in: {e}");
    }
    // an SSP: its SSD as a link, its FMU twice, its FMU as a link
    let text = ssd(r#"<ssd:Elements><ssd:Component name="p" source="resources/Probe.fmu"/></ssd:Elements>"#);
    let fmu = std::fs::read(probe()).unwrap();
    let fmu = fmu.as_slice();
    let cases: Vec<(Entries, &str)> = vec![
        (vec![("SystemStructure.ssd", b"/etc/passwd", 0o120777), ("resources/Probe.fmu", fmu, 0o644)], "entry 'SystemStructure.ssd' is a symbolic link (to '/etc/passwd')"),
        (vec![("SystemStructure.ssd", text.as_bytes(), 0o644), ("resources/Probe.fmu", fmu, 0o644), ("resources/Probe.fmu", b"PK garbage", 0o644)], "entry 'resources/Probe.fmu' appears twice"),
        (vec![("SystemStructure.ssd", text.as_bytes(), 0o644), ("resources/Probe.fmu", b"/tmp/x.fmu", 0o120777)], "entry 'resources/Probe.fmu' is a symbolic link (to '/tmp/x.fmu')"),
    ];
    for (entries, expected) in cases {
        let p = tmp.path().join("bad.ssp");
        zip_raw(&p, &entries);
        let e = ssp::read_ssp(&p, &tmp.path().join("x")).map(|_| ()).unwrap_err().to_string();
        assert!(e.starts_with(&format!("{}: ", p.display())) && e.contains(expected), "expected '{expected}' in: {e}");
    }
    // a source naming a folder of the archive, not an FMU file
    let p = ssp_with(tmp.path(), &ssd(r#"<ssd:Elements><ssd:Component name="p" source="resources/"/></ssd:Elements>"#), &[]);
    let e = ssp::read_ssp(&p, &tmp.path().join("y")).map(|_| ()).unwrap_err().to_string();
    assert!(e.contains("component 'p': its source 'resources/' is not a file of the archive") && !e.contains(tmp.path().join("y").to_str().unwrap()), "{e}");
}

/// A zip of empty stored files named `names`, written by hand (APPNOTE 4.3: local headers, the
/// central directory, its end record): the zip writer takes seconds for 10 000 entries. With
/// `zip64`, the count is given as a zip64 end record (4.3.14) declares it: `zip64` entries.
fn zip_of_empty_files(dest: &Path, names: &[String], zip64: Option<u64>) {
    let (mut out, mut central) = (Vec::new(), Vec::new());
    let u16le = |v: &mut Vec<u8>, x: usize| v.extend_from_slice(&u16::try_from(x).unwrap().to_le_bytes());
    let u32le = |v: &mut Vec<u8>, x: usize| v.extend_from_slice(&u32::try_from(x).unwrap().to_le_bytes());
    for name in names {
        let offset = out.len();
        out.extend_from_slice(&[0x50, 0x4b, 0x03, 0x04, 20, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
        out.extend_from_slice(&[0; 12]); // crc, sizes
        u16le(&mut out, name.len());
        u16le(&mut out, 0);
        out.extend_from_slice(name.as_bytes());
        central.extend_from_slice(&[0x50, 0x4b, 0x01, 0x02, 20, 3, 20, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
        central.extend_from_slice(&[0; 12]);
        u16le(&mut central, name.len());
        central.extend_from_slice(&[0; 8]); // extra, comment, disk, internal attributes
        u32le(&mut central, 0o100644 << 16);
        u32le(&mut central, offset);
        central.extend_from_slice(name.as_bytes());
    }
    let (start, size) = (out.len(), central.len());
    out.extend_from_slice(&central);
    let mut count = names.len();
    if let Some(n) = zip64 {
        let record = out.len() as u64;
        out.extend_from_slice(&[0x50, 0x4b, 0x06, 0x06]);
        out.extend_from_slice(&44u64.to_le_bytes());
        out.extend_from_slice(&[45, 3, 45, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
        for x in [n, n, size as u64, start as u64] {
            out.extend_from_slice(&x.to_le_bytes());
        }
        out.extend_from_slice(&[0x50, 0x4b, 0x06, 0x07, 0, 0, 0, 0]);
        out.extend_from_slice(&record.to_le_bytes());
        out.extend_from_slice(&1u32.to_le_bytes());
        count = 0xFFFF;
    }
    out.extend_from_slice(&[0x50, 0x4b, 0x05, 0x06, 0, 0, 0, 0]);
    u16le(&mut out, count);
    u16le(&mut out, count);
    u32le(&mut out, size);
    u32le(&mut out, start);
    u16le(&mut out, 0);
    std::fs::write(dest, out).unwrap();
}

/// 200 000 entries (29 s and 200 000 files unpacked before): refused from the archive's
/// directory, before any is unpacked.
#[test]
fn the_number_of_entries_is_bounded_before_unpacking() {
    let tmp = tempfile::tempdir().unwrap();
    let n = cosim::MAX_ARCHIVE_ENTRIES + 1;
    for (name, first) in [("many.fmu", "modelDescription.xml"), ("many.ssp", "SystemStructure.ssd")] {
        let p = tmp.path().join(name);
        let names: Vec<String> = std::iter::once(first.to_owned()).chain((1..n).map(|i| format!("resources/{i}"))).collect();
        zip_of_empty_files(&p, &names, None);
        let t = std::time::Instant::now();
        let e = if name.ends_with(".fmu") { open_error(&p) } else { ssp::read_ssp(&p, &tmp.path().join("x")).map(|_| ()).unwrap_err().to_string() };
        eprintln!("{name}: refused in {:.3} s", t.elapsed().as_secs_f64());
        assert!(e.contains(&format!("has {n} entries, more than the limit of {}", cosim::MAX_ARCHIVE_ENTRIES)), "{e}");
        assert!(!tmp.path().join("x").exists(), "nothing unpacked");
    }
    // at the limit, the archive is read (and found to be no FMU for what it lacks)
    let p = tmp.path().join("limit.fmu");
    let names: Vec<String> = std::iter::once("modelDescription.xml".to_owned()).chain((1..n - 1).map(|i| format!("resources/{i}"))).collect();
    zip_of_empty_files(&p, &names, None);
    let e = open_error(&p);
    assert!(!e.contains("entries") && e.contains("modelDescription.xml"), "{e}");
    // 200 001 entries declared the zip64 way (more than a 16-bit count holds): refused by the
    // count, without reading the directory
    let p = tmp.path().join("zip64.fmu");
    zip_of_empty_files(&p, &["modelDescription.xml".to_owned()], Some(200_001));
    let e = open_error(&p);
    assert!(e.contains(&format!("the FMU archive has 200001 entries, more than the limit of {}", cosim::MAX_ARCHIVE_ENTRIES)), "{e}");
}

/// Entries that fit no folder, and libraries this process cannot load, named as such: a file
/// entry that another entry puts a file into (before: "File exists" or "Not a directory" with
/// the temporary folder's path); a library built for another machine (before: "cannot open
/// shared object file: No such file or directory", for a file that is there) or that is no
/// ELF library at all ("file too short"). An instance the FMU refuses to make without logging
/// a word says that it returned NULL (before, the message ended with "failed: ").
#[test]
fn entries_that_fit_no_folder_and_foreign_libraries_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let md = probe_md();
    let mut so = Vec::new();
    zip::ZipArchive::new(std::fs::File::open(probe()).unwrap()).unwrap().by_name("binaries/linux64/Probe.so").unwrap().read_to_end(&mut so).unwrap();
    let lib = "binaries/linux64/Probe.so";
    let mut aarch64 = so.clone();
    aarch64[18..20].copy_from_slice(&183u16.to_le_bytes());
    let mut elf32 = so.clone();
    elf32[4] = 1;
    let cases: Vec<(Entries, &str)> = vec![
        (vec![("modelDescription.xml", md.as_bytes(), 0o644), ("resources", b"x", 0o644), ("resources/a.txt", b"y", 0o644), (lib, &so, 0o755)], "entry 'resources' is a file, and the entry 'resources/a.txt' puts it in a folder of that name"),
        (vec![("modelDescription.xml", md.as_bytes(), 0o644), ("binaries", b"x", 0o644), (lib, &so, 0o755)], "entry 'binaries' is a file, and the entry 'binaries/linux64/Probe.so' puts it in a folder of that name"),
        (vec![("modelDescription.xml", md.as_bytes(), 0o644), (lib, &aarch64, 0o755)], "binaries/linux64/Probe.so is built for aarch64, not for this machine (x86_64)"),
        (vec![("modelDescription.xml", md.as_bytes(), 0o644), (lib, &elf32, 0o755)], "binaries/linux64/Probe.so is a 32-bit library; this process is 64-bit"),
        (vec![("modelDescription.xml", md.as_bytes(), 0o644), (lib, b"not a library\n", 0o755)], "binaries/linux64/Probe.so is not a shared library (no ELF header)"),
    ];
    for (entries, expected) in cases {
        let p = tmp.path().join("bad.fmu");
        zip_raw(&p, &entries);
        let e = open_error(&p);
        assert!(e.starts_with("sys.ssp/resources/Probe.fmu: ") && e.contains(expected) && !e.contains("/tmp/"), "expected '{expected}' in: {e}");
    }
    let fmu = cosim::Fmu::open(&probe_with_md(tmp.path(), &md.replace("probe0000001", "probe0000002"))).unwrap();
    let e = cosim::Slave::new(&fmu, "p", false).map(|_| ()).unwrap_err().to_string();
    assert!(e.ends_with("fmi2Instantiate of 'p' returned NULL (no instance) and logged nothing"), "{e}");
}


/// FMI 3.0's value rules (2.4.7) at import too: a start outside [min, max], min > max, a start
/// that is not a number (each was accepted before; the FMI 3.0 reader checked only the names,
/// the value references and the types' own ranges).
#[test]
fn fmi3_values_outside_their_declared_range_are_refused() {
    let gain = r#"<Float64 name="gain" valueReference="5" causality="parameter" variability="fixed" start="2"/>"#;
    let cases = [
        ("start_gt_max", r#"start="2" max="1""#, "variable 'gain': start 2 is outside its range [-inf, 1]"),
        ("min_gt_max", r#"start="2" min="3" max="1""#, "variable 'gain': min 3 > max 1"),
        ("start_nan", r#"start="NaN""#, "variable 'gain': start NaN is not a finite number"),
    ];
    for (file, attrs, expected) in cases {
        let fmu = common::build_probe3(file, &|md: &str| {
            assert!(md.contains(gain));
            md.replace(gain, &gain.replace(r#"start="2""#, attrs))
        });
        let e = match cosim::Fmu::open(&fmu) {
            Ok(_) => panic!("{file} was opened"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains("modelDescription.xml: ") && e.contains(expected), "expected '{expected}' in: {e}");
    }
}

/// A component's source as the SSD may spell it: `./resources/Probe.fmu` is the archive's
/// `resources/Probe.fmu` (before: "is not in the archive"), and an `.ssp` nested as a
/// component is named as what it is (before: "the archive has no modelDescription.xml").
#[test]
fn a_source_with_a_dot_folder_is_found_and_a_nested_ssp_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    let p = ssp_with(tmp.path(), &ssd(r#"<ssd:Elements><ssd:Component name="p" source="./resources/Probe.fmu"/></ssd:Elements>"#), &[]);
    let (sys, fmus) = ssp::read_ssp(&p, &tmp.path().join("a")).unwrap();
    assert_eq!((sys.components.len(), fmus.len()), (1, 1));
    assert!(cosim::Fmu::open(&fmus[0]).is_ok());
    let inner = std::fs::read(&p).unwrap();
    let outer = tmp.path().join("outer.ssp");
    zip_files(&outer, &[("SystemStructure.ssd", ssd(r#"<ssd:Elements><ssd:Component name="q" source="resources/inner.ssp"/></ssd:Elements>"#).into_bytes()), ("resources/inner.ssp", inner)]);
    let e = ssp::read_ssp(&outer, &tmp.path().join("b")).map(|_| ()).unwrap_err().to_string();
    assert!(e.ends_with("component 'q': its source 'resources/inner.ssp' is an SSP (a system nested as a package), which is not read: put its elements in this system's SSD as an ssd:System"), "{e}");
}

/// A component's source is a URI reference (SSP 1.0, RFC 3986 section 2.1): its
/// percent-encoded octets are decoded before the archive is searched, `resources/Pro%62e.fmu`
/// being the archive's `resources/Probe.fmu` (before: "resources/Pro%62e.fmu is not in the
/// archive"), and a `%` that is no valid escape is named as such.
#[test]
fn a_source_is_a_uri_reference_with_its_escapes_decoded() {
    let tmp = tempfile::tempdir().unwrap();
    let p = ssp_with(tmp.path(), &ssd(r#"<ssd:Elements><ssd:Component name="p" source="resources/Pro%62e.fmu"/></ssd:Elements>"#), &[]);
    let (sys, fmus) = ssp::read_ssp(&p, &tmp.path().join("a")).unwrap();
    assert_eq!(sys.components[0].source, "resources/Probe.fmu");
    assert!(cosim::Fmu::open(&fmus[0]).is_ok());
    for (i, (source, expected)) in [
        ("resources/Pro%6.fmu", "component 'p': its source 'resources/Pro%6.fmu' has a '%' at byte 14 that is no percent-escape (a % and two hex digits, RFC 3986)"),
        ("resources/Probe.fmu%", "component 'p': its source 'resources/Probe.fmu%' has a '%' at byte 20 that is no percent-escape (a % and two hex digits, RFC 3986)"),
        ("resources/Pr%FFbe.fmu", "component 'p': its source 'resources/Pr%FFbe.fmu' decodes to bytes that are not UTF-8"),
        ("resources/Pr%00be.fmu", "component 'p': its source 'resources/Pr%00be.fmu' decodes to a NUL byte"),
    ]
    .into_iter()
    .enumerate()
    {
        let dir = tmp.path().join(format!("bad{i}"));
        std::fs::create_dir(&dir).unwrap();
        let p = ssp_with(&dir, &ssd(&format!(r#"<ssd:Elements><ssd:Component name="p" source="{source}"/></ssd:Elements>"#)), &[]);
        let e = ssp::read_ssp(&p, &dir.join("a")).map(|_| ()).unwrap_err().to_string();
        assert!(e.contains(expected), "expected '{expected}' in: {e}");
    }
}
