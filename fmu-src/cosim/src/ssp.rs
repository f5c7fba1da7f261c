//! Systems of FMUs in SSP 1.0: a `SystemStructure.ssd` (components with their FMU source and
//! parameter values, connections, default experiment) inside an `.ssp` zip archive with the
//! FMUs under `resources/`. Written so that other tools (fmpy.ssp among them) can run the same
//! systems; read back by the master.

use quick_xml::Reader;
use quick_xml::events::{BytesStart, Event};
use std::fmt::Write as _;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// A connector of a component: (name, kind "input"/"output"/"parameter", type "Real"/...).
pub type ConnectorInfo = (String, String, String);

/// A parameter value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

/// One FMU instance of the system.
#[derive(Debug, Clone, PartialEq)]
pub struct Component {
    pub name: String,
    /// The FMU, relative to the .ssp root (e.g. `resources/Battery.fmu`).
    pub source: String,
    pub parameters: Vec<(String, Value)>,
}

/// `start.connector -> end.connector`.
#[derive(Debug, Clone, PartialEq)]
pub struct Connection {
    pub start_element: String,
    pub start_connector: String,
    pub end_element: String,
    pub end_connector: String,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct System {
    pub name: String,
    pub components: Vec<Component>,
    pub connections: Vec<Connection>,
    pub start_time: f64,
    pub stop_time: Option<f64>,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn attr(e: &BytesStart, key: &str) -> Option<String> {
    e.attributes()
        .flatten()
        .find(|a| a.key.local_name().as_ref() == key.as_bytes())
        .and_then(|a| a.unescape_value().ok().map(|v| v.into_owned()))
}

impl System {
    pub fn component(&self, name: &str) -> Option<&Component> {
        self.components.iter().find(|c| c.name == name)
    }

    /// The `SystemStructure.ssd` text. `connectors(component)` gives each component's
    /// connectors (name, kind "input"/"output"/"parameter", type "Real"/...), from its FMU.
    pub fn to_ssd(&self, connectors: &dyn Fn(&Component) -> Vec<ConnectorInfo>) -> String {
        let mut x = String::new();
        let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
        let _ = writeln!(
            x,
            r#"<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="{}" generationTool="cosim">"#,
            esc(&self.name)
        );
        let _ = writeln!(x, r#"  <ssd:System name="{}">"#, esc(&self.name));
        let _ = writeln!(x, "    <ssd:Elements>");
        for c in &self.components {
            let _ = writeln!(
                x,
                r#"      <ssd:Component name="{}" type="application/x-fmu-sharedlibrary" source="{}">"#,
                esc(&c.name),
                esc(&c.source)
            );
            let conns = connectors(c);
            if !conns.is_empty() {
                let _ = writeln!(x, "        <ssd:Connectors>");
                for (name, kind, ty) in conns {
                    let _ = writeln!(x, r#"          <ssd:Connector name="{}" kind="{kind}"><ssc:{ty}/></ssd:Connector>"#, esc(&name));
                }
                let _ = writeln!(x, "        </ssd:Connectors>");
            }
            if !c.parameters.is_empty() {
                let _ = writeln!(x, "        <ssd:ParameterBindings>\n          <ssd:ParameterBinding>\n            <ssd:ParameterValues>");
                let _ = writeln!(x, r#"              <ssv:ParameterSet version="1.0" name="{}">"#, esc(&c.name));
                let _ = writeln!(x, "                <ssv:Parameters>");
                for (name, v) in &c.parameters {
                    let value = match v {
                        Value::Real(r) => format!(r#"<ssv:Real value="{r:?}"/>"#),
                        Value::Integer(i) => format!(r#"<ssv:Integer value="{i}"/>"#),
                        Value::Boolean(b) => format!(r#"<ssv:Boolean value="{b}"/>"#),
                        Value::String(s) => format!(r#"<ssv:String value="{}"/>"#, esc(s)),
                    };
                    let _ = writeln!(x, r#"                  <ssv:Parameter name="{}">{value}</ssv:Parameter>"#, esc(name));
                }
                let _ = writeln!(x, "                </ssv:Parameters>\n              </ssv:ParameterSet>");
                let _ = writeln!(x, "            </ssd:ParameterValues>\n          </ssd:ParameterBinding>\n        </ssd:ParameterBindings>");
            }
            let _ = writeln!(x, "      </ssd:Component>");
        }
        let _ = writeln!(x, "    </ssd:Elements>");
        if !self.connections.is_empty() {
            let _ = writeln!(x, "    <ssd:Connections>");
            for c in &self.connections {
                let _ = writeln!(
                    x,
                    r#"      <ssd:Connection startElement="{}" startConnector="{}" endElement="{}" endConnector="{}"/>"#,
                    esc(&c.start_element),
                    esc(&c.start_connector),
                    esc(&c.end_element),
                    esc(&c.end_connector)
                );
            }
            let _ = writeln!(x, "    </ssd:Connections>");
        }
        let _ = writeln!(x, "  </ssd:System>");
        let stop = self.stop_time.map(|s| format!(r#" stopTime="{s:?}""#)).unwrap_or_default();
        let _ = writeln!(x, r#"  <ssd:DefaultExperiment startTime="{:?}"{stop}/>"#, self.start_time);
        let _ = writeln!(x, "</ssd:SystemStructureDescription>");
        x
    }

    /// Reads a `SystemStructure.ssd` (namespace prefixes are ignored: elements are matched by
    /// their local names). `origin` names the file in errors.
    pub fn from_ssd(xml: &str, origin: &str) -> Result<System, String> {
        let mut reader = Reader::from_str(xml);
        let mut sys = System::default();
        let mut component: Option<Component> = None;
        let mut parameter: Option<String> = None;
        let mut depth_system = 0usize;
        loop {
            let ev = reader
                .read_event()
                .map_err(|e| format!("{origin}: XML error at byte {}: {e}", reader.buffer_position()))?;
            match ev {
                Event::Eof => break,
                Event::Start(ref e) | Event::Empty(ref e) => {
                    let empty = matches!(ev, Event::Empty(_));
                    let name = e.local_name();
                    match name.as_ref() {
                        b"System" => {
                            depth_system += 1;
                            if depth_system > 1 {
                                return Err(format!("{origin}: nested systems are not supported"));
                            }
                            sys.name = attr(e, "name").unwrap_or_default();
                        }
                        b"Component" => {
                            let name = attr(e, "name").ok_or_else(|| format!("{origin}: a Component has no name"))?;
                            let source = attr(e, "source").ok_or_else(|| format!("{origin}: Component '{name}' has no source"))?;
                            let c = Component { name, source, parameters: Vec::new() };
                            if empty {
                                sys.components.push(c);
                            } else {
                                component = Some(c);
                            }
                        }
                        b"Parameter" => parameter = attr(e, "name"),
                        b"Real" | b"Integer" | b"Boolean" | b"String" if parameter.is_some() => {
                            let (Some(p), Some(c)) = (parameter.clone(), component.as_mut()) else { continue };
                            let raw = attr(e, "value").ok_or_else(|| format!("{origin}: parameter '{p}' has no value"))?;
                            let bad = |_| format!("{origin}: parameter '{p}' of '{}': bad value '{raw}'", c.name);
                            let v = match name.as_ref() {
                                b"Real" => Value::Real(
                                    raw.trim()
                                        .parse::<f64>()
                                        .map_err(|e| bad(e.to_string()))
                                        .and_then(|x| if x.is_finite() { Ok(x) } else { Err(bad("not finite".into())) })?,
                                ),
                                b"Integer" => Value::Integer(raw.parse().map_err(|e: std::num::ParseIntError| bad(e.to_string()))?),
                                // XML Schema's xs:boolean: true, false, 1 or 0 (surrounding whitespace collapsed)
                                b"Boolean" => Value::Boolean(match raw.trim() {
                                    "true" | "1" => true,
                                    "false" | "0" => false,
                                    _ => return Err(bad("a Boolean is true, false, 1 or 0".into())),
                                }),
                                _ => Value::String(raw.clone()),
                            };
                            c.parameters.push((p, v));
                        }
                        b"Connection" => {
                            let get = |k: &str| attr(e, k).ok_or_else(|| format!("{origin}: a Connection has no {k}"));
                            sys.connections.push(Connection {
                                start_element: get("startElement")?,
                                start_connector: get("startConnector")?,
                                end_element: get("endElement")?,
                                end_connector: get("endConnector")?,
                            });
                        }
                        b"DefaultExperiment" => {
                            let time = |k: &str| -> Result<Option<f64>, String> {
                                match attr(e, k) {
                                    None => Ok(None),
                                    Some(s) => match s.trim().parse::<f64>() {
                                        Ok(x) if x.is_finite() => Ok(Some(x)),
                                        _ => Err(format!("{origin}: the DefaultExperiment's {k} '{s}' is not a finite number")),
                                    },
                                }
                            };
                            sys.start_time = time("startTime")?.unwrap_or(0.0);
                            sys.stop_time = time("stopTime")?;
                        }
                        _ => {}
                    }
                }
                Event::End(ref e) => match e.local_name().as_ref() {
                    b"Component" => sys.components.extend(component.take()),
                    b"Parameter" => parameter = None,
                    _ => {}
                },
                _ => {}
            }
        }
        if sys.components.is_empty() {
            return Err(format!("{origin}: the system has no components"));
        }
        for (i, c) in sys.components.iter().enumerate() {
            if sys.components[..i].iter().any(|d| d.name == c.name) {
                return Err(format!("{origin}: two components are named '{}' (names must be unique)", c.name));
            }
        }
        for (i, c) in sys.connections.iter().enumerate() {
            if let Some(d) = sys.connections[..i].iter().find(|d| d.end_element == c.end_element && d.end_connector == c.end_connector) {
                return Err(format!(
                    "{origin}: the input {}.{} is connected twice (from {}.{} and from {}.{}); an input takes one source",
                    c.end_element, c.end_connector, d.start_element, d.start_connector, c.start_element, c.start_connector
                ));
            }
        }
        for c in &sys.connections {
            for el in [&c.start_element, &c.end_element] {
                if sys.component(el).is_none() {
                    return Err(format!("{origin}: a connection names the unknown component '{el}'"));
                }
            }
        }
        Ok(sys)
    }
}

/// Writes `<dest>.ssp`: `SystemStructure.ssd` and the FMUs (`fmus`: archive path, file on disk).
/// Written to a temporary file and renamed, so a failure leaves no half-written archive.
pub fn write_ssp(dest: &Path, ssd: &str, fmus: &[(String, PathBuf)]) -> Result<(), String> {
    let tmp = dest.with_extension("ssp.partial");
    let result = (|| -> Result<(), String> {
        let file = std::fs::File::create(&tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
        let mut zip = zip::ZipWriter::new(file);
        let opts = zip::write::SimpleFileOptions::default();
        zip.start_file("SystemStructure.ssd", opts).map_err(|e| e.to_string())?;
        zip.write_all(ssd.as_bytes()).map_err(|e| e.to_string())?;
        for (name, path) in fmus {
            let data = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
            zip.start_file(name.as_str(), opts.compression_method(zip::CompressionMethod::Stored)).map_err(|e| e.to_string())?;
            zip.write_all(&data).map_err(|e| e.to_string())?;
        }
        zip.finish().map_err(|e| e.to_string())?;
        Ok(())
    })();
    match result {
        Ok(()) => std::fs::rename(&tmp, dest).map_err(|e| format!("{}: {e}", dest.display())),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Reads the `SystemStructure.ssd` of an `.ssp` and extracts its FMUs into `dir`; returns the
/// system and, per component, the path of its FMU on disk.
pub fn read_ssp(path: &Path, dir: &Path) -> Result<(System, Vec<PathBuf>), String> {
    let origin = path.display().to_string();
    let mut zip = crate::open_archive(path, ".ssp").map_err(|e| format!("{origin}: {e}"))?;
    let mut ssd = Vec::new();
    let limit = crate::MAX_MODEL_DESCRIPTION_BYTES;
    zip.by_name("SystemStructure.ssd")
        .map_err(|_| format!("{origin}: no SystemStructure.ssd"))?
        .take(limit + 1)
        .read_to_end(&mut ssd)
        .map_err(|e| format!("{origin}: SystemStructure.ssd: {e}"))?;
    if ssd.len() as u64 > limit {
        return Err(format!("{origin}: SystemStructure.ssd is more than the limit of {limit} bytes"));
    }
    let ssd = String::from_utf8(ssd).map_err(|e| format!("{origin}: SystemStructure.ssd is not UTF-8: {e}"))?;
    let mut budget = crate::MAX_ARCHIVE_BYTES;
    let sys = System::from_ssd(&ssd, &format!("{origin}/SystemStructure.ssd"))?;
    let mut paths = Vec::new();
    for c in &sys.components {
        let rel = Path::new(&c.source);
        if rel.is_absolute() || rel.components().any(|p| matches!(p, std::path::Component::ParentDir)) {
            return Err(format!("{origin}: component '{}' has the source '{}' outside the archive", c.name, c.source));
        }
        let dest = dir.join(rel);
        if !dest.is_file() {
            let mut entry = zip
                .by_name(&c.source)
                .map_err(|_| format!("{origin}: component '{}': {} is not in the archive", c.name, c.source))?;
            if let Some(parent) = dest.parent() {
                std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
            }
            let mut out = std::fs::File::create(&dest).map_err(|e| format!("{}: {e}", dest.display()))?;
            crate::copy_bounded(&mut entry, &c.source, &mut out, &mut budget).map_err(|e| format!("{origin}: {e}"))?;
        }
        paths.push(dest);
    }
    Ok((sys, paths))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> System {
        System {
            name: "pack & load".into(),
            components: vec![
                Component {
                    name: "battery".into(),
                    source: "resources/Battery.fmu".into(),
                    parameters: vec![("SOC_init".into(), Value::Real(0.55)), ("n_modules".into(), Value::Integer(38)), ("ocv_table".into(), Value::String("a<b>.csv".into()))],
                },
                Component { name: "load".into(), source: "resources/Load.fmu".into(), parameters: vec![] },
            ],
            connections: vec![Connection {
                start_element: "load".into(),
                start_connector: "i".into(),
                end_element: "battery".into(),
                end_connector: "i_batt".into(),
            }],
            start_time: 0.0,
            stop_time: Some(1180.0),
        }
    }

    #[test]
    fn ssd_round_trip() {
        let s = sample();
        let xml = s.to_ssd(&|_| vec![("i_batt".into(), "input".into(), "Real".into())]);
        let back = System::from_ssd(&xml, "t.ssd").unwrap();
        assert_eq!(back, s);
    }

    /// Booleans as XML Schema's xs:boolean; names unique; an input driven once.
    #[test]
    fn booleans_are_strict_names_unique_inputs_driven_once() {
        let with = |b: &str| sample().to_ssd(&|_| vec![]).replace(r#"<ssv:Integer value="38"/>"#, &format!(r#"<ssv:Boolean value="{b}"/>"#));
        for (raw, v) in [("true", true), ("1", true), ("false", false), ("0", false), (" true ", true)] {
            let s = System::from_ssd(&with(raw), "t.ssd").unwrap();
            assert_eq!(s.components[0].parameters[1].1, Value::Boolean(v), "{raw}");
        }
        let real = |r: &str| sample().to_ssd(&|_| vec![]).replace(r#"<ssv:Real value="0.55"/>"#, &format!(r#"<ssv:Real value="{r}"/>"#));
        assert!(System::from_ssd(&real("NaN"), "t.ssd").unwrap_err().contains("parameter 'SOC_init' of 'battery': bad value 'NaN'"));
        let stop = sample().to_ssd(&|_| vec![]).replace(r#"stopTime="1180.0""#, r#"stopTime="soon""#);
        assert_eq!(System::from_ssd(&stop, "t.ssd").unwrap_err(), "t.ssd: the DefaultExperiment's stopTime 'soon' is not a finite number");
        for raw in ["maybe", "TRUE", "yes", ""] {
            let e = System::from_ssd(&with(raw), "t.ssd").unwrap_err();
            assert_eq!(e, format!("t.ssd: parameter 'n_modules' of 'battery': bad value '{raw}'"), "{raw}");
        }
        let mut s = sample();
        s.components[1].name = "battery".into();
        s.connections.clear();
        assert_eq!(System::from_ssd(&s.to_ssd(&|_| vec![]), "t.ssd").unwrap_err(), "t.ssd: two components are named 'battery' (names must be unique)");
        let mut s = sample();
        s.connections.push(Connection { start_element: "battery".into(), start_connector: "u".into(), end_element: "battery".into(), end_connector: "i_batt".into() });
        assert_eq!(
            System::from_ssd(&s.to_ssd(&|_| vec![]), "t.ssd").unwrap_err(),
            "t.ssd: the input battery.i_batt is connected twice (from load.i and from battery.u); an input takes one source"
        );
    }

    #[test]
    fn unknown_component_in_a_connection_is_an_error() {
        let mut s = sample();
        s.connections[0].end_element = "nobody".into();
        let xml = s.to_ssd(&|_| vec![]);
        assert!(System::from_ssd(&xml, "t.ssd").unwrap_err().contains("unknown component 'nobody'"));
    }
}
