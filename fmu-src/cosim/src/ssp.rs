//! Systems of FMUs in SSP 1.0: a `SystemStructure.ssd` (components with their FMU source and
//! parameter values, connections, default experiment) inside an `.ssp` zip archive with the
//! FMUs under `resources/`. Written so that other tools (fmpy.ssp among them) can run the same
//! systems; read back by the master.

use quick_xml::Reader;
use quick_xml::events::{BytesStart, Event};
use std::collections::{HashMap, HashSet};
use std::fmt::Write as _;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use crate::Error;
use fmi_model_description::xml::escape as esc;

/// A connector of a component: (name, kind "input"/"output"/"parameter", type "Real"/...; an
/// Enumeration is written as an Integer connector, see [`System::to_ssd`]).
pub type ConnectorInfo = (String, String, String);

/// A parameter value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `ssv:Real` (set into a Real or Float variable).
    Real(f64),
    /// `ssv:Integer` (set into an Integer, Enumeration or integer variable).
    Integer(i32),
    /// `ssv:Boolean`.
    Boolean(bool),
    /// `ssv:String`.
    String(String),
}

/// One FMU instance of the system.
#[derive(Debug, Clone, PartialEq)]
pub struct Component {
    /// The instance name (unique in the system).
    pub name: String,
    /// The FMU, relative to the .ssp root (e.g. `resources/Battery.fmu`).
    pub source: String,
    /// The values its parameter bindings give (variable name, value), in order: a later one
    /// of a name wins.
    pub parameters: Vec<(String, Value)>,
}

/// `start.connector -> end.connector`.
#[derive(Debug, Clone, PartialEq)]
pub struct Connection {
    /// The component the value comes from (empty: the system).
    pub start_element: String,
    /// Its output (or the system's input connector).
    pub start_connector: String,
    /// The component the value goes to (empty: the system).
    pub end_element: String,
    /// Its input (or the system's output connector).
    pub end_connector: String,
    /// What is done to the value on its way (`ssc:LinearTransformation`, ...): none is the
    /// value passed as it is.
    pub transformation: Option<Transformation>,
}

impl Connection {
    /// `start_element.start_connector -> end_element.end_connector`, the value passed as it is
    /// (an empty element name: the system's own connector).
    pub fn new(start_element: &str, start_connector: &str, end_element: &str, end_connector: &str) -> Connection {
        Connection {
            start_element: start_element.into(),
            start_connector: start_connector.into(),
            end_element: end_element.into(),
            end_connector: end_connector.into(),
            transformation: None,
        }
    }
}

/// A transformation of the value a connection passes (SSP 1.0, `ssc:GTransformationChoice`
/// "to be applied to a value prior to its use in a connection"), applied each time the value is
/// passed, as libcosim's `linear_transformation_connection` does.
#[derive(Debug, Clone, PartialEq)]
pub enum Transformation {
    /// `ssc:LinearTransformation`: destination = factor · source + offset, on a connection of
    /// Reals.
    Linear {
        /// The factor (1 where the SSD gives none).
        factor: f64,
        /// The offset (0 where the SSD gives none).
        offset: f64,
    },
    /// `ssc:BooleanMappingTransformation`: each (source, target) `ssc:MapEntry`, on a connection
    /// of Booleans; a value no entry maps stops the run with an error naming the connection.
    Boolean(Vec<(bool, bool)>),
    /// `ssc:IntegerMappingTransformation`: each (source, target) `ssc:MapEntry`, on a connection
    /// of Integers or Enumerations; a value no entry maps stops the run with an error naming the
    /// connection.
    Integer(Vec<(i32, i32)>),
}

impl Transformation {
    /// The value the destination gets for the source's `v` (a Boolean as 0 or 1), or `None`
    /// where a mapping has no entry for `v` or a linear one gives no finite number.
    pub fn apply(&self, v: f64) -> Option<f64> {
        match self {
            Transformation::Linear { factor, offset } => Some(v * factor + offset).filter(|y| y.is_finite()),
            Transformation::Boolean(map) => map.iter().find(|(s, _)| *s == (v != 0.0)).map(|&(_, t)| if t { 1.0 } else { 0.0 }),
            Transformation::Integer(map) => map.iter().find(|(s, _)| f64::from(*s) == v).map(|&(_, t)| f64::from(t)),
        }
    }

    /// The element's name in the SSD, for messages.
    pub fn element(&self) -> &'static str {
        match self {
            Transformation::Linear { .. } => "ssc:LinearTransformation",
            Transformation::Boolean(_) => "ssc:BooleanMappingTransformation",
            Transformation::Integer(_) => "ssc:IntegerMappingTransformation",
        }
    }
}

/// A connector of the system itself (`ssd:System/ssd:Connectors`): an input feeds the
/// components' inputs it is connected to, an output is recorded under its name.
#[derive(Debug, Clone, PartialEq)]
pub struct SystemConnector {
    /// Its name.
    pub name: String,
    /// "input", "output" or "parameter".
    pub kind: String,
    /// "Real", "Integer", "Boolean", "String" (empty when the SSD gives none).
    pub type_name: String,
}

/// A system of FMU components: what an `.ssp` holds, or what is built in code (with
/// `..System::default()` for what is left out).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct System {
    /// The system's name.
    pub name: String,
    /// Its components, each an FMU instance.
    pub components: Vec<Component>,
    /// An empty element name in a connection means the system's own connector.
    pub connections: Vec<Connection>,
    /// The system's own connectors.
    pub connectors: Vec<SystemConnector>,
    /// The system's own parameter bindings: values of its input and parameter connectors.
    pub parameters: Vec<(String, Value)>,
    /// The `DefaultExperiment`'s start time \[s\] (0 where none is given).
    pub start_time: f64,
    /// The `DefaultExperiment`'s stop time \[s\], if given.
    pub stop_time: Option<f64>,
    /// The names the system's parameter bindings give values for that are neither its input
    /// or parameter connectors nor `component.parameter` of one of its components: in SSP 1.0.1
    /// values for parameters that match no connector are ignored; their names are kept here to
    /// be reported (see [`crate::master::ignore_unmatched`]).
    pub ignored: Vec<String>,
}

impl System {
    /// A system of the one FMU `file` (described by `md`), run alone: one component named by
    /// its model identifier, nothing connected, its inputs at their start values (as fmpy's
    /// `simulate_fmu` runs an FMU), over its `DefaultExperiment` where it has one.
    pub fn of_fmu(md: &fmi_model_description::ModelDescription, file: &std::path::Path) -> System {
        let name = md.model_identifier().unwrap_or(md.model_name.as_str()).to_owned();
        let de = md.default_experiment.clone().unwrap_or_default();
        System {
            name: name.clone(),
            components: vec![Component { name, source: file.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(), parameters: Vec::new() }],
            start_time: de.start_time.unwrap_or(0.0),
            stop_time: de.stop_time,
            ..System::default()
        }
    }
}


/// `<ssv:Parameters>` with one `<ssv:Parameter>` per value, indented by `pad`.
fn write_parameters(x: &mut String, parameters: &[(String, Value)], pad: &str) {
    let _ = writeln!(x, "{pad}<ssv:Parameters>");
    for (name, v) in parameters {
        let value = match v {
            Value::Real(r) => format!(r#"<ssv:Real value="{r:?}"/>"#),
            Value::Integer(i) => format!(r#"<ssv:Integer value="{i}"/>"#),
            Value::Boolean(b) => format!(r#"<ssv:Boolean value="{b}"/>"#),
            Value::String(s) => format!(r#"<ssv:String value="{}"/>"#, esc(s)),
        };
        let _ = writeln!(x, r#"{pad}  <ssv:Parameter name="{}">{value}</ssv:Parameter>"#, esc(name));
    }
    let _ = writeln!(x, "{pad}</ssv:Parameters>");
}

/// An `.ssv` file of `parameters` (for `ssd:ParameterBinding source="..."` and for tools that
/// read parameter sets, e.g. fmpy.ssp's `parameter_set`).
pub fn to_ssv(name: &str, parameters: &[(String, Value)]) -> String {
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(x, r#"<ssv:ParameterSet xmlns:ssv="{SSV_NS}" version="1.0" name="{}">"#, esc(name));
    write_parameters(&mut x, parameters, "  ");
    let _ = writeln!(x, "</ssv:ParameterSet>");
    x
}

/// The well-formedness checks of every XML file read ([`fmi_model_description::xml`]): an
/// undefined entity or a character XML does not allow is named with its line and column.
fn check_xml(xml: &str, origin: &str) -> Result<(), String> {
    fmi_model_description::xml::check_document(xml).map_err(|m| format!("{origin}: {m}"))
}

/// An attribute's value (the document was checked by [`check_xml`] first: its references
/// resolve).
fn attr(e: &BytesStart, key: &str) -> Option<String> {
    e.attributes()
        .flatten()
        .find(|a| a.key.local_name().as_ref() == key.as_bytes())
        .and_then(|a| a.unescape_value().ok().map(|v| v.into_owned()))
}

/// A `source` attribute as the path it names: a URI reference (SSP 1.0 section 2.2, RFC 3986
/// section 2.1) has its percent-encoded octets decoded (`Pro%62e.fmu` is `Probe.fmu`); a `%`
/// that is no escape, bytes that are not UTF-8 or a NUL are the error's reason.
pub fn uri_path(source: &str) -> Result<String, String> {
    let b = source.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b.get(i + 1..i + 3).and_then(|h| std::str::from_utf8(h).ok()).and_then(|h| u8::from_str_radix(h, 16).ok());
            let Some(byte) = hex else { return Err(format!("has a '%' at byte {} that is no percent-escape (a % and two hex digits, RFC 3986)", i + 1)) };
            out.push(byte);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    if out.contains(&0) {
        return Err("decodes to a NUL byte".into());
    }
    String::from_utf8(out).map_err(|_| "decodes to bytes that are not UTF-8".into())
}

/// `path` as a URI reference for a `source` attribute (the inverse of [`uri_path`]): each
/// byte that RFC 3986 does not allow in a path (section 3.3: unreserved, sub-delims, `:`,
/// `@`, `/`), a `%` among them, percent-encoded.
fn uri_ref(path: &str) -> String {
    let mut s = String::with_capacity(path.len());
    for &c in path.as_bytes() {
        if c.is_ascii_alphanumeric() || b"-._~!$&'()*+,;=:@/".contains(&c) {
            s.push(char::from(c));
        } else {
            let _ = write!(s, "%{c:02X}");
        }
    }
    s
}

impl System {
    /// The component of that name.
    pub fn component(&self, name: &str) -> Option<&Component> {
        self.components.iter().find(|c| c.name == name)
    }

    /// The `SystemStructure.ssd` text. `connectors(component)` gives each component's
    /// connectors (name, kind "input"/"output"/"parameter", type "Real"/...), from its FMU; an
    /// Enumeration's connector is written as `ssc:Integer`. The components' inline parameter
    /// sets all bear the system's name.
    pub fn to_ssd(&self, connectors: &dyn Fn(&Component) -> Vec<ConnectorInfo>) -> String {
        let mut x = String::new();
        let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
        let _ = writeln!(
            x,
            r#"<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="{}" generationTool="cosim">"#,
            esc(&self.name)
        );
        let _ = writeln!(x, r#"  <ssd:System name="{}">"#, esc(&self.name));
        if !self.connectors.is_empty() {
            let _ = writeln!(x, "    <ssd:Connectors>");
            for k in &self.connectors {
                let ty = if k.type_name.is_empty() { String::new() } else { format!("<ssc:{}/>", k.type_name) };
                let _ = writeln!(x, r#"      <ssd:Connector name="{}" kind="{}">{ty}</ssd:Connector>"#, esc(&k.name), esc(&k.kind));
            }
            let _ = writeln!(x, "    </ssd:Connectors>");
        }
        if !self.parameters.is_empty() {
            let _ = writeln!(x, "    <ssd:ParameterBindings>\n      <ssd:ParameterBinding>\n        <ssd:ParameterValues>");
            let _ = writeln!(x, r#"          <ssv:ParameterSet version="1.0" name="{}">"#, esc(&self.name));
            write_parameters(&mut x, &self.parameters, "            ");
            let _ = writeln!(x, "          </ssv:ParameterSet>\n        </ssd:ParameterValues>\n      </ssd:ParameterBinding>\n    </ssd:ParameterBindings>");
        }
        let _ = writeln!(x, "    <ssd:Elements>");
        for c in &self.components {
            let _ = writeln!(
                x,
                r#"      <ssd:Component name="{}" type="application/x-fmu-sharedlibrary" source="{}">"#,
                esc(&c.name),
                esc(&uri_ref(&c.source))
            );
            let conns = connectors(c);
            if !conns.is_empty() {
                let _ = writeln!(x, "        <ssd:Connectors>");
                for (name, kind, ty) in conns {
                    // An Enumeration as an Integer: libcosim's SSP reader aborts on an
                    // ssc:Enumeration connector ("Don't know how to handle Enumeration type!")
                    // and ecos's reads it as a Real; FMI 2.0 sets an Enumeration with
                    // fmi2SetInteger, by its item's value (the value the bindings give).
                    let ty = if ty == "Enumeration" || ty.starts_with("Enumeration:") { "Integer" } else { ty.as_str() };
                    let _ = writeln!(x, r#"          <ssd:Connector name="{}" kind="{kind}"><ssc:{ty}/></ssd:Connector>"#, esc(&name));
                }
                let _ = writeln!(x, "        </ssd:Connectors>");
            }
            if !c.parameters.is_empty() {
                // Every component's set under the one name, the system's: ecos gathers the
                // inline sets of all components by name and applies one named set
                // (`init(parameter_set=...)`), so one name is one parameterization of the whole
                // system (libcosim applies each component's first set, whatever its name).
                let _ = writeln!(x, "        <ssd:ParameterBindings>\n          <ssd:ParameterBinding>\n            <ssd:ParameterValues>");
                let _ = writeln!(x, r#"              <ssv:ParameterSet version="1.0" name="{}">"#, esc(&self.name));
                write_parameters(&mut x, &c.parameters, "                ");
                let _ = writeln!(x, "              </ssv:ParameterSet>");
                let _ = writeln!(x, "            </ssd:ParameterValues>\n          </ssd:ParameterBinding>\n        </ssd:ParameterBindings>");
            }
            let _ = writeln!(x, "      </ssd:Component>");
        }
        let _ = writeln!(x, "    </ssd:Elements>");
        if !self.connections.is_empty() {
            let _ = writeln!(x, "    <ssd:Connections>");
            for c in &self.connections {
                let element = |k: &str, e: &str| if e.is_empty() { String::new() } else { format!(r#" {k}="{}""#, esc(e)) };
                let _ = writeln!(
                    x,
                    r#"      <ssd:Connection{} startConnector="{}"{} endConnector="{}"/>"#,
                    element("startElement", &c.start_element),
                    esc(&c.start_connector),
                    element("endElement", &c.end_element),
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

    /// Reads a `SystemStructure.ssd` that refers to no other file (namespace prefixes are
    /// ignored: elements are matched by their local names). `origin` names the file in errors.
    pub fn from_ssd(xml: &str, origin: &str) -> Result<System, Error> {
        System::from_ssd_with(xml, origin, &|name| Err(format!("{name} cannot be read here (only inside an .ssp)")))
    }

    /// Reads a `SystemStructure.ssd`; `resource(path)` gives the text of a file of the archive
    /// (an `.ssv` or `.ssm` named by a `source` attribute, relative to the archive's root).
    ///
    /// Supported (SSP 1.0): a system of FMU components, its nested systems flattened (their
    /// components named `sub.component`, connections through their connectors followed to the
    /// sources); the components' parameter bindings, inline
    /// (`ssv:ParameterSet` in `ssd:ParameterValues`) or by `source="resources/x.ssv"`, with a
    /// parameter mapping (`ssm:ParameterMapping`, inline or by `source`) whose entries rename
    /// (and, for Reals, scale by `ssc:LinearTransformation`); system-level connectors (connections
    /// without an element), and the system's own parameter bindings (values of its input
    /// connectors, or of `component.parameter`; a name that is neither is ignored, as SSP 1.0.1
    /// has it, and kept in [`System::ignored`]); `ssd:DefaultExperiment`; connections with an
    /// `ssc:LinearTransformation`, `ssc:BooleanMappingTransformation` or
    /// `ssc:IntegerMappingTransformation` ([`Transformation`]). Refused by name, never skipped:
    /// components that are not FMUs or are Model Exchange only, a binding's
    /// `prefix` or `sourceBase="component"`, mapping transformations in a parameter mapping,
    /// `ssc:EnumerationMappingTransformation` on a connection, `ssv:Enumeration` and
    /// `ssv:Binary` values, signal dictionaries.
    /// A file `resource` cannot give is an error naming it, with the reason `resource` returns.
    pub fn from_ssd_with(xml: &str, origin: &str, resource: &dyn Fn(&str) -> Result<String, String>) -> Result<System, Error> {
        System::parse_ssd(xml, origin, resource).map_err(Error::Ssp)
    }

    fn parse_ssd(xml: &str, origin: &str, resource: &dyn Fn(&str) -> Result<String, String>) -> Result<System, String> {
        check_xml(xml, origin)?;
        let mut reader = Reader::from_str(xml);
        let mut sys = System::default();
        let mut component: Option<Component> = None;
        let mut binding: Option<Binding> = None;
        let mut depth_system = 0usize;
        // the systems that contain the one being read, each with the sub-systems flattened
        // into it so far (their names and connectors)
        let mut outer: Vec<(System, Vec<SubSystem>)> = Vec::new();
        let mut subs: Vec<SubSystem> = Vec::new();
        let mut connector: Option<SystemConnector> = None;
        let mut in_connection = false;
        loop {
            let at = reader.buffer_position() as usize;
            // where the element just read begins, for messages
            let place = || {
                let (l, c) = fmi_model_description::xml::line_col(xml, at);
                format!("at line {l}:{c}")
            };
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
                            let name = attr(e, "name").unwrap_or_default();
                            if depth_system > crate::MAX_SYSTEM_DEPTH {
                                return Err(format!("{origin}: systems nested more than {} deep ({}: sub-system '{}'): refused", crate::MAX_SYSTEM_DEPTH, place(), name.escape_debug()));
                            }
                            if depth_system > 1 {
                                // a sub-system: read as a system of its own, then flattened
                                if component.is_some() || binding.is_some() || connector.is_some() {
                                    return Err(format!("{origin}: a System inside a Component, binding or connector ({})", place()));
                                }
                                if name.trim().is_empty() {
                                    return Err(format!("{origin}: a sub-system has no name ({})", place()));
                                }
                                outer.push((std::mem::take(&mut sys), std::mem::take(&mut subs)));
                            }
                            sys.name = name;
                            if empty {
                                close_system(&mut sys, &mut subs, &mut outer, &mut depth_system, origin)?;
                            }
                        }
                        b"Component" => {
                            let name = attr(e, "name").ok_or_else(|| format!("{origin}: a Component has no name ({})", place()))?;
                            if name.trim().is_empty() {
                                return Err(format!("{origin}: a Component has an empty name ({})", place()));
                            }
                            let source = attr(e, "source").ok_or_else(|| format!("{origin}: Component '{name}' has no source"))?;
                            let source = uri_path(&source).map_err(|why| format!("{origin}: component '{name}': its source '{source}' {why}"))?;
                            let ty = attr(e, "type").unwrap_or_else(|| "application/x-fmu-sharedlibrary".into());
                            if ty != "application/x-fmu-sharedlibrary" {
                                return Err(format!("{origin}: Component '{name}' is of type '{ty}': only FMUs (application/x-fmu-sharedlibrary) are supported"));
                            }
                            if attr(e, "implementation").is_some_and(|i| i == "ModelExchange") {
                                return Err(format!("{origin}: Component '{name}': implementation=\"ModelExchange\" is not supported (Co-Simulation only)"));
                            }
                            let c = Component { name, source, parameters: Vec::new() };
                            if empty {
                                sys.components.push(c);
                            } else {
                                component = Some(c);
                            }
                        }
                        b"SignalDictionary" | b"SignalDictionaryReference" => {
                            return Err(format!("{origin}: signal dictionaries are not supported"));
                        }
                        b"Connector" if component.is_none() && depth_system >= 1 => {
                            let name = attr(e, "name").ok_or_else(|| format!("{origin}: a system Connector has no name ({})", place()))?;
                            if name.trim().is_empty() {
                                return Err(format!("{origin}: a system Connector has an empty name ({})", place()));
                            }
                            let kind = attr(e, "kind").ok_or_else(|| format!("{origin}: system connector '{name}' has no kind"))?;
                            if !matches!(kind.as_str(), "input" | "output" | "parameter") {
                                return Err(format!("{origin}: system connector '{name}' of kind '{kind}' is not supported (input, output or parameter)"));
                            }
                            let c = SystemConnector { name, kind, type_name: String::new() };
                            if empty {
                                sys.connectors.push(c);
                            } else {
                                connector = Some(c);
                            }
                        }
                        b"Real" | b"Integer" | b"Boolean" | b"String" | b"Enumeration" | b"Binary" if connector.is_some() && binding.is_none() => {
                            if let Some(c) = connector.as_mut() {
                                c.type_name = String::from_utf8_lossy(name.as_ref()).into_owned();
                            }
                        }
                        b"ParameterBinding" => {
                            if attr(e, "prefix").is_some_and(|p| !p.is_empty()) {
                                return Err(format!("{origin}: a ParameterBinding with a prefix is not supported"));
                            }
                            if attr(e, "sourceBase").is_some_and(|b| b == "component") {
                                return Err(format!("{origin}: a ParameterBinding with sourceBase=\"component\" is not supported"));
                            }
                            if let Some(t) = attr(e, "type")
                                && t != "application/x-ssp-parameter-set"
                            {
                                return Err(format!("{origin}: a ParameterBinding of type '{t}' is not supported (application/x-ssp-parameter-set)"));
                            }
                            let mut b = Binding::default();
                            if let Some(src) = attr(e, "source") {
                                let src = uri_path(&src).map_err(|why| format!("{origin}: ParameterBinding source '{src}' {why}"))?;
                                let text = resource(&src).map_err(|m| format!("{origin}: ParameterBinding source '{src}': {m}"))?;
                                // named as inside the archive: <file>.ssp/resources/x.ssv
                                let base = origin.strip_suffix("SystemStructure.ssd").unwrap_or("");
                                b.values = parse_ssv_of(&text, &format!("{base}{src}"), component.as_ref().map(|c| c.name.as_str()))?;
                            }
                            if empty {
                                apply_binding(&mut sys, component.as_mut(), b, origin)?;
                            } else {
                                binding = Some(b);
                            }
                        }
                        b"ParameterSet" if binding.is_some() => {
                            // inline: read the element's whole text and parse it as an .ssv
                            let text = element_text(&mut reader, e, empty, xml, origin)?;
                            if let Some(b) = binding.as_mut() {
                                b.values.extend(parse_ssv_of(&text, origin, component.as_ref().map(|c| c.name.as_str()))?);
                            }
                        }
                        b"ParameterMapping" if binding.is_some() => {
                            let text = if let Some(src) = attr(e, "source") {
                                if !empty {
                                    reader.read_to_end(e.name()).map_err(|x| format!("{origin}: {x}"))?;
                                }
                                let base = origin.strip_suffix("SystemStructure.ssd").unwrap_or("");
                                let src = uri_path(&src).map_err(|why| format!("{origin}: ParameterMapping source '{src}' {why}"))?;
                                let text = resource(&src).map_err(|m| format!("{origin}: ParameterMapping source '{src}': {m}"))?;
                                (text, format!("{base}{src}"))
                            } else {
                                (element_text(&mut reader, e, empty, xml, origin)?, origin.to_owned())
                            };
                            if let Some(b) = binding.as_mut() {
                                b.mapping.extend(parse_ssm(&text.0, &text.1)?);
                            }
                        }
                        b"Connection" => {
                            let get = |k: &str| attr(e, k).ok_or_else(|| format!("{origin}: a Connection has no {k}"));
                            sys.connections.push(Connection {
                                start_element: attr(e, "startElement").unwrap_or_default(),
                                start_connector: get("startConnector")?,
                                end_element: attr(e, "endElement").unwrap_or_default(),
                                end_connector: get("endConnector")?,
                                transformation: None,
                            });
                            in_connection = !empty;
                        }
                        b"LinearTransformation" | b"BooleanMappingTransformation" | b"IntegerMappingTransformation" | b"EnumerationMappingTransformation" if in_connection => {
                            let c = sys.connections.last_mut().ok_or_else(|| format!("{origin}: a transformation outside a Connection ({})", place()))?;
                            let what = || format!("{origin}: the connection {}.{} -> {}.{}", c.start_element, c.start_connector, c.end_element, c.end_connector);
                            if c.transformation.is_some() {
                                return Err(format!("{} has two transformations (one at most)", what()));
                            }
                            c.transformation = Some(match name.as_ref() {
                                b"LinearTransformation" => {
                                    let (factor, offset) = linear(e, origin)?;
                                    Transformation::Linear { factor, offset }
                                }
                                b"BooleanMappingTransformation" => Transformation::Boolean(Vec::new()),
                                b"IntegerMappingTransformation" => Transformation::Integer(Vec::new()),
                                _ => return Err(format!("{} has an ssc:EnumerationMappingTransformation, which is not supported (Linear, Boolean and Integer mappings are)", what())),
                            });
                        }
                        b"MapEntry" if in_connection => {
                            let c = sys.connections.last_mut().ok_or_else(|| format!("{origin}: a MapEntry outside a Connection ({})", place()))?;
                            let what = format!("{origin}: the connection {}.{} -> {}.{}", c.start_element, c.start_connector, c.end_element, c.end_connector);
                            let get = |k: &str| attr(e, k).ok_or_else(|| format!("{what}: a MapEntry has no {k} ({})", place()));
                            let (source, target) = (get("source")?, get("target")?);
                            let bad = |v: &str| format!("{what}: the MapEntry's value '{v}' is not of the mapping's type ({})", place());
                            match c.transformation.as_mut() {
                                Some(Transformation::Boolean(map)) => {
                                    let (s, t) = (xs_boolean(&source).ok_or_else(|| bad(&source))?, xs_boolean(&target).ok_or_else(|| bad(&target))?);
                                    if map.iter().any(|(k, _)| *k == s) {
                                        return Err(format!("{what}: the source value {s} is mapped twice"));
                                    }
                                    map.push((s, t));
                                }
                                Some(Transformation::Integer(map)) => {
                                    let int = |v: &str| v.trim().parse::<i32>().map_err(|_| bad(v));
                                    let (s, t) = (int(&source)?, int(&target)?);
                                    if map.iter().any(|(k, _)| *k == s) {
                                        return Err(format!("{what}: the source value {s} is mapped twice"));
                                    }
                                    map.push((s, t));
                                }
                                _ => return Err(format!("{what}: a MapEntry outside a Boolean or Integer mapping ({})", place())),
                            }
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
                    b"System" => close_system(&mut sys, &mut subs, &mut outer, &mut depth_system, origin)?,
                    b"Component" => sys.components.extend(component.take()),
                    b"Connector" => sys.connectors.extend(connector.take()),
                    b"Connection" => {
                        in_connection = false;
                        let unmapped = |c: &&Connection| match &c.transformation {
                            Some(Transformation::Boolean(m)) => m.is_empty(),
                            Some(Transformation::Integer(m)) => m.is_empty(),
                            _ => false,
                        };
                        if let Some(c) = sys.connections.last().filter(unmapped) {
                            return Err(format!(
                                "{origin}: the connection {}.{} -> {}.{}: its mapping has no MapEntry (one at least)",
                                c.start_element, c.start_connector, c.end_element, c.end_connector
                            ));
                        }
                    }
                    b"ParameterBinding" => {
                        if let Some(b) = binding.take() {
                            apply_binding(&mut sys, component.as_mut(), b, origin)?;
                        }
                    }
                    _ => {}
                },
                _ => {}
            }
        }
        System::finish(sys, &subs, true, origin)
    }

    /// The checks of a system read (`top`: the SSD's system, else a sub-system; the
    /// sub-systems flattened into it: `subs`), its connections
    /// through the sub-systems' connectors followed to their components, and its bindings of
    /// `component.parameter` given to the components.
    fn finish(mut sys: System, subs: &[SubSystem], top: bool, origin: &str) -> Result<System, String> {
        // (a sub-system may hold nothing to run: the system around it must)
        if sys.components.is_empty() && top {
            let which = if sys.name.is_empty() { String::new() } else { format!(" '{}'", sys.name) };
            return Err(format!("{origin}: the system{which} has no components"));
        }
        bind_subsystem_inputs(&mut sys, subs, origin)?;
        resolve_subsystems(&mut sys, subs, origin)?;
        // Every check below is one pass with hashed look-ups: a system of 40 000 components and
        // 80 000 connections is checked in milliseconds.
        let mut components: HashMap<&str, usize> = HashMap::with_capacity(sys.components.len());
        for (i, c) in sys.components.iter().enumerate() {
            if components.insert(c.name.as_str(), i).is_some() {
                return Err(format!("{origin}: two components are named '{}' (names must be unique)", c.name));
            }
        }
        let mut inputs: HashMap<(&str, &str), &Connection> = HashMap::with_capacity(sys.connections.len());
        for c in &sys.connections {
            if let Some(d) = inputs.insert((c.end_element.as_str(), c.end_connector.as_str()), c) {
                let what = if c.end_element.is_empty() {
                    format!("the system '{}''s output {}", sys.name, c.end_connector)
                } else {
                    format!("the input {}.{}", c.end_element, c.end_connector)
                };
                return Err(format!(
                    "{origin}: {what} is connected twice (from {}.{} and from {}.{}); an input takes one source",
                    d.start_element, d.start_connector, c.start_element, c.start_connector
                ));
            }
        }
        let connectors: HashMap<&str, &SystemConnector> = sys.connectors.iter().map(|k| (k.name.as_str(), k)).collect();
        for c in &sys.connections {
            for (el, conn, start) in [(&c.start_element, &c.start_connector, true), (&c.end_element, &c.end_connector, false)] {
                if el.is_empty() {
                    // the system's own connector: an input starts connections, an output ends them
                    let want = if start { ["input", "parameter"].as_slice() } else { ["output"].as_slice() };
                    match connectors.get(conn.as_str()) {
                        None => return Err(format!("{origin}: a connection names the system connector '{conn}', which the system does not declare")),
                        Some(k) if !want.contains(&k.kind.as_str()) => {
                            return Err(format!("{origin}: the system's {} connector '{conn}' cannot {} a connection", k.kind, if start { "start" } else { "end" }));
                        }
                        Some(_) => {}
                    }
                } else if !components.contains_key(el.as_str()) {
                    return Err(format!("{origin}: a connection names the unknown component '{el}'"));
                }
            }
            if c.start_element.is_empty() && c.end_element.is_empty() {
                return Err(format!("{origin}: the connection {} -> {} joins two system connectors (a pass-through), which is not supported", c.start_connector, c.end_connector));
            }
        }
        // The system's bindings: a system connector's value, or `component.parameter` (applied
        // after the component's own bindings: the system's value wins).
        let settable: HashSet<String> = sys.connectors.iter().filter(|k| k.kind != "output").map(|k| k.name.clone()).collect();
        let components: HashMap<String, usize> = components.into_iter().map(|(k, i)| (k.to_owned(), i)).collect();
        let mut own = Vec::new();
        for (name, v) in std::mem::take(&mut sys.parameters) {
            if settable.contains(&name) {
                own.push((name, v));
                continue;
            }
            // component.parameter, where either may contain dots (a sub-system's components
            // are named sub.component): the longest component name that prefixes it
            let comp = name
                .rmatch_indices('.')
                .filter_map(|(dot, _)| components.get(&name[..dot]).map(|&i| (i, name[dot + 1..].to_owned())))
                .find(|(_, p)| !p.is_empty());
            match comp.and_then(|(i, p)| sys.components.get_mut(i).map(|c| (c, p))) {
                Some((c, p)) => c.parameters.push((p, v)),
                None => sys.ignored.push(name),
            }
        }
        sys.parameters = own;
        Ok(sys)
    }
}

/// A sub-system flattened into the system that contains it: its name and connectors.
type SubSystem = (String, Vec<SystemConnector>);

/// Ends the `ssd:System` being read: a sub-system is checked as a system of its own and
/// flattened into the system around it (which becomes the one being read again).
fn close_system(sys: &mut System, subs: &mut Vec<SubSystem>, outer: &mut Vec<(System, Vec<SubSystem>)>, depth: &mut usize, origin: &str) -> Result<(), String> {
    *depth = depth.saturating_sub(1);
    let Some((parent, parent_subs)) = outer.pop() else { return Ok(()) };
    let sub = System::finish(std::mem::replace(sys, parent), subs, false, origin)?;
    *subs = parent_subs;
    subs.push((sub.name.clone(), sub.connectors.clone()));
    flatten(sys, sub, origin)
}

/// Moves the sub-system `sub` into `sys`: its components named `sub.component`, its
/// connections kept with its own connectors as the element `sub` (followed to their sources by
/// [`resolve_subsystems`]), the values its binding gives its input connectors given to the
/// component inputs they feed (a connection from outside overrides them, as for the system's
/// own inputs), what it ignored listed as `sub.name`.
fn flatten(sys: &mut System, mut sub: System, origin: &str) -> Result<(), String> {
    let prefix = format!("{}.", sub.name);
    for (k, v) in &sub.parameters {
        for c in sub.connections.iter().filter(|c| c.start_element.is_empty() && c.start_connector == *k && !c.end_element.is_empty()) {
            if let Some(t) = &c.transformation {
                return Err(format!("{origin}: the sub-system '{}': a {} on the connection from its input '{k}', which its binding sets, is not supported", sub.name, t.element()));
            }
            if let Some(comp) = sub.components.iter_mut().find(|x| x.name == c.end_element) {
                comp.parameters.push((c.end_connector.clone(), v.clone()));
            }
        }
    }
    for mut c in sub.components {
        c.name = format!("{prefix}{}", c.name);
        sys.components.push(c);
    }
    let rename = |e: &str| if e.is_empty() { sub.name.clone() } else { format!("{prefix}{e}") };
    for mut c in sub.connections {
        c.start_element = rename(&c.start_element);
        c.end_element = rename(&c.end_element);
        sys.connections.push(c);
    }
    sys.ignored.extend(sub.ignored.into_iter().map(|n| format!("{prefix}{n}")));
    Ok(())
}

/// The system's values of its sub-systems' input and parameter connectors (`sub.k`), each
/// given to the component inputs the connector feeds, as the sub-system's own binding of `k`
/// is (see [`flatten`]); taken out of the system's own values.
fn bind_subsystem_inputs(sys: &mut System, subs: &[SubSystem], origin: &str) -> Result<(), String> {
    let settable = |name: &str| {
        subs.iter().find_map(|(n, ks)| {
            let k = name.strip_prefix(n.as_str())?.strip_prefix('.')?;
            ks.iter().any(|x| x.name == k && x.kind != "output").then(|| (n.clone(), k.to_owned()))
        })
    };
    let mut own = Vec::new();
    for (name, v) in std::mem::take(&mut sys.parameters) {
        let Some((sub, k)) = settable(&name) else {
            own.push((name, v));
            continue;
        };
        let mut fed: Vec<(String, String)> = Vec::new();
        for c in sys.connections.iter().filter(|c| c.start_element == sub && c.start_connector == k) {
            if let Some(t) = &c.transformation {
                return Err(format!("{origin}: a {} on the connection from the sub-system '{sub}''s input '{k}', which the binding '{name}' sets, is not supported", t.element()));
            }
            fed.push((c.end_element.clone(), c.end_connector.clone()));
        }
        for (el, input) in fed {
            if let Some(comp) = sys.components.iter_mut().find(|x| x.name == el) {
                comp.parameters.push((input, v.clone()));
            }
        }
    }
    sys.parameters = own;
    Ok(())
}

/// Replaces the connections through the connectors of the sub-systems `subs` (flattened into
/// `sys`: element `sub`, connector `k`) by connections from the source each chain starts at, as
/// fmpy.ssp follows them: a component output or the system's own input. A chain whose start
/// nothing feeds is dropped (its inputs keep their start values or the values the sub-system's
/// binding gave them). A transformation along the chain is kept; two are refused.
fn resolve_subsystems(sys: &mut System, subs: &[SubSystem], origin: &str) -> Result<(), String> {
    if subs.is_empty() {
        return Ok(());
    }
    let declared: HashMap<&str, &[SystemConnector]> = subs.iter().map(|(n, k)| (n.as_str(), k.as_slice())).collect();
    for (n, _) in subs {
        if sys.components.iter().any(|c| c.name == *n) {
            return Err(format!("{origin}: a component and a sub-system are both named '{n}' (names must be unique)"));
        }
    }
    let name = |c: &Connection| format!("{}.{} -> {}.{}", c.start_element, c.start_connector, c.end_element, c.end_connector);
    // each sub-system connector a connection ends at, and the connection
    let mut feeds: HashMap<(&str, &str), &Connection> = HashMap::new();
    for c in &sys.connections {
        for (el, k, start) in [(&c.start_element, &c.start_connector, true), (&c.end_element, &c.end_connector, false)] {
            if let Some(ks) = declared.get(el.as_str()) {
                // from outside, a sub-system's input or parameter is fed, its output feeds
                let want: &[&str] = if start { &["output"] } else { &["input", "parameter"] };
                let from_outside = !c.start_element.starts_with(&format!("{el}.")) && !c.end_element.starts_with(&format!("{el}."));
                let ok = |kind: &str| if from_outside { want.contains(&kind) } else { true };
                match ks.iter().find(|x| x.name == *k) {
                    None => return Err(format!("{origin}: the connection {} names the connector '{k}' of the sub-system '{el}', which it does not declare", name(c))),
                    Some(x) if !ok(&x.kind) => return Err(format!("{origin}: the connection {}: the sub-system '{el}''s {} connector '{k}' cannot {} it", name(c), x.kind, if start { "start" } else { "end" })),
                    Some(_) => {}
                }
            }
        }
        if declared.contains_key(c.end_element.as_str())
            && let Some(d) = feeds.insert((c.end_element.as_str(), c.end_connector.as_str()), c)
        {
            return Err(format!("{origin}: the connector {}.{} is connected twice (by {} and by {})", c.end_element, c.end_connector, name(d), name(c)));
        }
    }
    let mut out = Vec::with_capacity(sys.connections.len());
    'each: for c in sys.connections.iter().filter(|c| !declared.contains_key(c.end_element.as_str())) {
        let mut c = c.clone();
        let mut hops = 0usize;
        while declared.contains_key(c.start_element.as_str()) {
            let key = (c.start_element.clone(), c.start_connector.clone());
            let Some(up) = feeds.get(&(key.0.as_str(), key.1.as_str())) else { continue 'each };
            c.transformation = match (c.transformation.take(), &up.transformation) {
                (Some(t), Some(u)) => {
                    return Err(format!("{origin}: the connections {} and {} both transform the value ({} and {}): one transformation along a chain is supported", name(up), name(&c), u.element(), t.element()));
                }
                (t, u) => t.or_else(|| u.clone()),
            };
            c.start_element.clone_from(&up.start_element);
            c.start_connector.clone_from(&up.start_connector);
            hops += 1;
            if hops > sys.connections.len() {
                return Err(format!("{origin}: the connection {} goes round the sub-systems' connectors in a loop", name(&c)));
            }
        }
        out.push(c);
    }
    sys.connections = out;
    Ok(())
}

/// A parameter mapping entry: the name in the parameter set, the connector it sets, and a
/// linear transformation (factor, offset) for Reals.
type MappingEntry = (String, String, Option<(f64, f64)>);

/// A parameter binding being read: its values and its mapping.
#[derive(Default)]
struct Binding {
    values: Vec<(String, Value)>,
    /// (source name in the set, target connector, linear (factor, offset)).
    mapping: Vec<MappingEntry>,
}

/// Applies a binding to the component it is in, or else to the system (where a name
/// `component.parameter` goes to that component, and any other name to a system connector).
fn apply_binding(sys: &mut System, component: Option<&mut Component>, b: Binding, origin: &str) -> Result<(), String> {
    let mut values = Vec::new();
    // the first entry of a name maps it
    let mut mapping: HashMap<&str, &MappingEntry> = HashMap::with_capacity(b.mapping.len());
    for m in &b.mapping {
        mapping.entry(m.0.as_str()).or_insert(m);
    }
    for (name, v) in b.values {
        match mapping.get(name.as_str()).copied() {
            None => values.push((name, v)),
            Some((_, target, linear)) => {
                let v = match (linear, v) {
                    (None, v) => v,
                    (Some((f, o)), v @ (Value::Real(_) | Value::Integer(_))) => {
                        let x = match v {
                            Value::Integer(i) => f64::from(i),
                            Value::Real(x) => x,
                            _ => f64::NAN,
                        };
                        let y = x * f + o;
                        if !y.is_finite() {
                            return Err(format!(
                                "{origin}: the LinearTransformation of '{name}' (factor {f:?}, offset {o:?}) gives {y} for its value {x:?}: not a finite number"
                            ));
                        }
                        Value::Real(y)
                    }
                    (Some(_), v) => return Err(format!("{origin}: a LinearTransformation maps '{name}', whose value {v:?} is not a number")),
                };
                values.push((target.clone(), v));
            }
        }
    }
    match component {
        Some(c) => c.parameters.extend(values),
        // resolved when the whole system has been read (its bindings precede its elements)
        None => sys.parameters.extend(values),
    }
    Ok(())
}

/// The text of the element `e` (whose start was just read) up to its end, as a document.
fn element_text(reader: &mut Reader<&[u8]>, e: &BytesStart, empty: bool, xml: &str, origin: &str) -> Result<String, String> {
    let tag = String::from_utf8_lossy(e.name().as_ref()).into_owned();
    let attrs = String::from_utf8_lossy(e.attributes_raw()).into_owned();
    // the namespace declarations of the document's root go with the fragment
    let ns = format!(r#" xmlns:ssv="{SSV_NS}" xmlns:ssm="{SSM_NS}" xmlns:ssc="{SSC_NS}""#);
    if empty {
        return Ok(format!("<{tag}{attrs}{ns}/>"));
    }
    let span = reader.read_to_end(e.name()).map_err(|x| format!("{origin}: {x}"))?;
    let inner = xml.get(span.start as usize..span.end as usize).unwrap_or_default();
    Ok(format!("<{tag}{attrs}{ns}>{inner}</{tag}>"))
}

const SSV_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
const SSM_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping";
const SSC_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";

/// The parameters of an `ssv:ParameterSet` (a whole `.ssv` file or an inline set).
pub fn parse_ssv(xml: &str, origin: &str) -> Result<Vec<(String, Value)>, Error> {
    parse_ssv_of(xml, origin, None).map_err(Error::Ssp)
}

/// [`parse_ssv`] of a set bound to `component` (named in the messages).
fn parse_ssv_of(xml: &str, origin: &str, component: Option<&str>) -> Result<Vec<(String, Value)>, String> {
    let of = component.map(|c| format!(" of '{c}'")).unwrap_or_default();
    check_xml(xml, origin)?;
    let mut reader = Reader::from_str(xml);
    let mut out = Vec::new();
    let mut parameter: Option<String> = None;
    let mut seen_set = false;
    let mut seen: HashSet<String> = HashSet::new();
    loop {
        let ev = reader.read_event().map_err(|e| format!("{origin}: XML error at byte {}: {e}", reader.buffer_position()))?;
        match ev {
            Event::Eof => break,
            Event::Start(ref e) | Event::Empty(ref e) => {
                let name = e.local_name();
                match name.as_ref() {
                    b"ParameterSet" => seen_set = true,
                    b"Parameter" => {
                        let name = attr(e, "name").ok_or_else(|| format!("{origin}: a Parameter has no name"))?;
                        if name.trim().is_empty() {
                            return Err(format!("{origin}: a Parameter has an empty name"));
                        }
                        parameter = Some(name);
                    }
                    b"Real" | b"Integer" | b"Boolean" | b"String" | b"Enumeration" | b"Binary" if parameter.is_some() => {
                        let p = parameter.clone().unwrap_or_default();
                        let ty = String::from_utf8_lossy(name.as_ref()).into_owned();
                        if ty == "Enumeration" || ty == "Binary" {
                            return Err(format!("{origin}: parameter '{p}': ssv:{ty} values are not supported"));
                        }
                        let raw = attr(e, "value").ok_or_else(|| format!("{origin}: parameter '{p}' has no value"))?;
                        let bad = || format!("{origin}: parameter '{p}'{of}: bad value '{raw}'");
                        let v = match ty.as_str() {
                            "Real" => Value::Real(raw.trim().parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(bad)?),
                            "Integer" => Value::Integer(raw.trim().parse().map_err(|_| bad())?),
                            "Boolean" => Value::Boolean(xs_boolean(&raw).ok_or_else(bad)?),
                            _ => Value::String(raw.clone()),
                        };
                        if !seen.insert(p.clone()) {
                            return Err(format!("{origin}: parameter '{p}' is given twice"));
                        }
                        out.push((p, v));
                    }
                    _ => {}
                }
            }
            Event::End(ref e) if e.local_name().as_ref() == b"Parameter" => parameter = None,
            _ => {}
        }
    }
    if !seen_set {
        return Err(format!("{origin}: no ssv:ParameterSet"));
    }
    Ok(out)
}

/// An XML Schema `xs:boolean` (`true`, `false`, `1`, `0`, blanks around allowed).
fn xs_boolean(raw: &str) -> Option<bool> {
    match raw.trim() {
        "true" | "1" => Some(true),
        "false" | "0" => Some(false),
        _ => None,
    }
}

/// An `ssc:LinearTransformation`'s (factor, offset), 1 and 0 where not given, each a finite
/// number.
fn linear(e: &BytesStart, origin: &str) -> Result<(f64, f64), String> {
    let num = |k: &str, d: f64| -> Result<f64, String> {
        attr(e, k).map_or(Ok(d), |s| {
            s.trim().parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| format!("{origin}: LinearTransformation {k}=\"{s}\" is not a finite number"))
        })
    };
    Ok((num("factor", 1.0)?, num("offset", 0.0)?))
}

/// The entries of an `ssm:ParameterMapping`: (source, target, linear (factor, offset)).
fn parse_ssm(xml: &str, origin: &str) -> Result<Vec<MappingEntry>, String> {
    check_xml(xml, origin)?;
    let mut reader = Reader::from_str(xml);
    let mut out: Vec<MappingEntry> = Vec::new();
    let mut in_entry = false;
    loop {
        let ev = reader.read_event().map_err(|e| format!("{origin}: XML error at byte {}: {e}", reader.buffer_position()))?;
        match ev {
            Event::Eof => break,
            Event::Start(ref e) | Event::Empty(ref e) => match e.local_name().as_ref() {
                b"MappingEntry" => {
                    let source = attr(e, "source").ok_or_else(|| format!("{origin}: a MappingEntry has no source"))?;
                    let target = attr(e, "target").ok_or_else(|| format!("{origin}: a MappingEntry has no target"))?;
                    out.push((source, target, None));
                    in_entry = matches!(ev, Event::Start(_));
                }
                b"LinearTransformation" if in_entry => {
                    let lin = linear(e, origin)?;
                    if let Some(last) = out.last_mut() {
                        last.2 = Some(lin);
                    }
                }
                other @ (b"BooleanMappingTransformation" | b"IntegerMappingTransformation" | b"EnumerationMappingTransformation") => {
                    return Err(format!("{origin}: parameter mappings with ssc:{} are not supported (only renaming and LinearTransformation)", String::from_utf8_lossy(other)));
                }
                _ => {}
            },
            Event::End(ref e) if e.local_name().as_ref() == b"MappingEntry" => in_entry = false,
            _ => {}
        }
    }
    Ok(out)
}

/// The components' parameters as one parameter set with `component.parameter` names, the form
/// fmpy.ssp applies (`simulate_ssp(..., parameter_set=read_ssv(ssp, resource))`): only the values
/// that differ from the FMU's start value, an Enumeration given by its item's name written as
/// its Integer value (fmpy.ssp sets neither Strings nor Enumeration names; a String that differs
/// from its start stays, for the importers that set Strings; a Boolean false is left out, since
/// fmpy.ssp would set it true). `md(component)` is its FMU's model description.
pub fn flat_parameter_set(system: &System, md: &dyn Fn(&Component) -> Option<fmi_model_description::ModelDescription>) -> Vec<(String, Value)> {
    use fmi_model_description::Start;
    let mut out = Vec::new();
    for c in &system.components {
        let md = md(c);
        for (name, v) in &c.parameters {
            let var = md.as_ref().and_then(|m| m.variable(name));
            let v = match (var, v) {
                (Some(var), Value::String(item)) if var.enumeration.is_some() => {
                    let items = md.as_ref().map(|m| m.enumeration_items(var).to_vec()).unwrap_or_default();
                    items.iter().find(|i| i.name == *item).map_or_else(|| v.clone(), |i| Value::Integer(i.value))
                }
                _ => v.clone(),
            };
            let same = match (var.and_then(|x| x.start()), &v) {
                (Some(Start::Real(a)), Value::Real(b)) => a.to_bits() == b.to_bits(),
                (Some(Start::Real(a)), Value::Integer(b)) => a == f64::from(*b),
                (Some(Start::Integer(a)), Value::Integer(b)) => a == *b,
                (Some(Start::Boolean(a)), Value::Boolean(b)) => a == *b,
                (Some(Start::String(a)), Value::String(b)) => a == *b,
                _ => false,
            };
            // fmpy.ssp sets a Boolean from an .ssv as `value != 0.0` on the text: always true
            let false_boolean = v == Value::Boolean(false);
            if !same && !false_boolean {
                out.push((format!("{}.{name}", c.name), v));
            }
        }
    }
    out
}

/// Writes `<dest>.ssp`: `SystemStructure.ssd` and the FMUs (`fmus`: archive path, file on disk).
/// Written to a temporary file and renamed, so a failure leaves no half-written archive. The
/// temporary file is a fresh one ([`crate::create_fresh`]): a link planted there is replaced,
/// never written through.
pub fn write_ssp(dest: &Path, ssd: &str, fmus: &[(String, PathBuf)]) -> Result<(), Error> {
    write_ssp_with(dest, ssd, fmus, &[])
}

/// [`write_ssp`] with text files besides (`texts`: archive path, content), e.g. `.ssv` files.
pub fn write_ssp_with(dest: &Path, ssd: &str, fmus: &[(String, PathBuf)], texts: &[(String, String)]) -> Result<(), Error> {
    write_archive(dest, ssd, fmus, texts).map_err(Error::Ssp)
}

fn write_archive(dest: &Path, ssd: &str, fmus: &[(String, PathBuf)], texts: &[(String, String)]) -> Result<(), String> {
    // The archive is made in memory (its FMUs are read whole anyway), then written: a write
    // that fails (a full disk) is one error naming the file, and the zip writer, which prints
    // on stderr when dropped unfinished, never sees it.
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default();
    zip.start_file("SystemStructure.ssd", opts).map_err(|e| e.to_string())?;
    zip.write_all(ssd.as_bytes()).map_err(|e| e.to_string())?;
    for (name, text) in texts {
        zip.start_file(name.as_str(), opts).map_err(|e| e.to_string())?;
        zip.write_all(text.as_bytes()).map_err(|e| e.to_string())?;
    }
    for (name, path) in fmus {
        let data = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        zip.start_file(name.as_str(), opts.compression_method(zip::CompressionMethod::Stored)).map_err(|e| e.to_string())?;
        zip.write_all(&data).map_err(|e| e.to_string())?;
    }
    let bytes = zip.finish().map_err(|e| e.to_string())?.into_inner();
    let tmp = dest.with_extension("ssp.partial");
    let written = crate::create_fresh(&tmp).map_err(String::from).and_then(|mut f| f.write_all(&bytes).and_then(|()| f.sync_all()).map_err(|e| e.to_string()));
    match written {
        Ok(()) => std::fs::rename(&tmp, dest).map_err(|e| format!("{}: {e}", dest.display())),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(format!("writing {} failed: {e}; {} is as before", tmp.display(), dest.display()))
        }
    }
}

/// Reads the `SystemStructure.ssd` of an `.ssp` and extracts its FMUs into `dir`; returns the
/// system and, per component, the path of its FMU on disk.
pub fn read_ssp(path: &Path, dir: &Path) -> Result<(System, Vec<PathBuf>), Error> {
    read_archive(path, dir).map_err(Error::Ssp)
}

fn read_archive(path: &Path, dir: &Path) -> Result<(System, Vec<PathBuf>), String> {
    let origin = path.display().to_string();
    let mut zip = crate::open_archive(path, ".ssp").map_err(|e| e.to_string())?;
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
    let zip = std::cell::RefCell::new(zip);
    let resource = |name: &str| -> Result<String, String> {
        let rel = Path::new(name);
        if rel.is_absolute() || rel.components().any(|p| matches!(p, std::path::Component::ParentDir)) {
            return Err("outside the archive".into());
        }
        let mut zip = zip.try_borrow_mut().map_err(|e| e.to_string())?;
        let entry = zip.by_name(name).map_err(|_| "not in the archive".to_string())?;
        let mut text = Vec::new();
        entry.take(limit + 1).read_to_end(&mut text).map_err(|e| e.to_string())?;
        if text.len() as u64 > limit {
            return Err(format!("more than the limit of {limit} bytes"));
        }
        String::from_utf8(text).map_err(|e| format!("not UTF-8: {e}"))
    };
    let sys = System::parse_ssd(&ssd, &format!("{origin}/SystemStructure.ssd"), &resource)?;
    let mut zip = zip.into_inner();
    let mut paths = Vec::new();
    for c in &sys.components {
        let rel = Path::new(&c.source);
        if rel.is_absolute() {
            return Err(format!("{origin}: component '{}' has the absolute source '{}', outside the archive", c.name, c.source));
        }
        // (refused even where it comes back inside: a source is an entry's path from the root)
        if rel.components().any(|p| matches!(p, std::path::Component::ParentDir)) {
            return Err(format!("{origin}: component '{}' has the source '{}' with a '..': a source names an entry of the archive from its root, without '..'", c.name, c.source));
        }
        if c.source.ends_with('/') || rel.file_name().is_none() {
            return Err(format!("{origin}: component '{}': its source '{}' is not a file of the archive (a folder)", c.name, c.source));
        }
        if rel.extension().is_some_and(|e| e.eq_ignore_ascii_case("ssp")) {
            return Err(format!(
                "{origin}: component '{}': its source '{}' is an SSP (a system nested as a package), which is not read: put its elements in this system's SSD as an ssd:System",
                c.name, c.source
            ));
        }
        // the entry's name: "./resources/x.fmu" is "resources/x.fmu" (a relative URI's "." folders)
        let name = rel.components().filter(|p| !matches!(p, std::path::Component::CurDir)).map(|p| p.as_os_str().to_string_lossy()).collect::<Vec<_>>().join("/");
        let dest = dir.join(&name);
        if !dest.is_file() {
            let mut entry = zip
                .by_name(&name)
                .map_err(|_| format!("{origin}: component '{}': {} is not in the archive", c.name, c.source))?;
            if entry.is_dir() {
                return Err(format!("{origin}: component '{}': its source '{}' is not a file of the archive (a folder)", c.name, c.source));
            }
            if let Some(parent) = dest.parent() {
                std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
            }
            let mut out = std::fs::File::create(&dest).map_err(|e| format!("{}: {e}", dest.display()))?;
            crate::copy_bounded(&mut entry, path, &c.source, &mut out, &dest, &mut budget).map_err(|e| e.to_string())?;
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
                transformation: None,
            }],
            start_time: 0.0,
            stop_time: Some(1180.0),
            ..System::default()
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
        assert!(System::from_ssd(&real("NaN"), "t.ssd").unwrap_err().to_string().contains("parameter 'SOC_init' of 'battery': bad value 'NaN'"));
        let stop = sample().to_ssd(&|_| vec![]).replace(r#"stopTime="1180.0""#, r#"stopTime="soon""#);
        assert_eq!(System::from_ssd(&stop, "t.ssd").unwrap_err().to_string(), "t.ssd: the DefaultExperiment's stopTime 'soon' is not a finite number");
        for raw in ["maybe", "TRUE", "yes", ""] {
            let e = System::from_ssd(&with(raw), "t.ssd").unwrap_err().to_string();
            assert_eq!(e, format!("t.ssd: parameter 'n_modules' of 'battery': bad value '{raw}'"), "{raw}");
        }
        let mut s = sample();
        s.components[1].name = "battery".into();
        s.connections.clear();
        assert_eq!(System::from_ssd(&s.to_ssd(&|_| vec![]), "t.ssd").unwrap_err().to_string(), "t.ssd: two components are named 'battery' (names must be unique)");
        let mut s = sample();
        s.connections.push(Connection { start_element: "battery".into(), start_connector: "u".into(), end_element: "battery".into(), end_connector: "i_batt".into(), transformation: None });
        assert_eq!(
            System::from_ssd(&s.to_ssd(&|_| vec![]), "t.ssd").unwrap_err().to_string(),
            "t.ssd: the input battery.i_batt is connected twice (from load.i and from battery.u); an input takes one source"
        );
    }

    #[test]
    fn unknown_component_in_a_connection_is_an_error() {
        let mut s = sample();
        s.connections[0].end_element = "nobody".into();
        let xml = s.to_ssd(&|_| vec![]);
        assert!(System::from_ssd(&xml, "t.ssd").unwrap_err().to_string().contains("unknown component 'nobody'"));
    }

    /// Every SSP function's error is the crate's one error type, its message the sentence itself.
    #[test]
    fn ssp_errors_are_the_crates_error() {
        let e = System::from_ssd("<ssd:SystemStructureDescription", "t.ssd").unwrap_err();
        assert!(matches!(&e, Error::Ssp(m) if m.starts_with("t.ssd: ") && *m == e.to_string()), "{e:?}");
        let e = read_ssp(Path::new("/nonexistent/x.ssp"), Path::new("/nonexistent/d")).unwrap_err();
        assert!(matches!(&e, Error::Ssp(m) if m.starts_with("/nonexistent/x.ssp: cannot open")), "{e:?}");
        assert!(matches!(parse_ssv("<x", "p.ssv"), Err(Error::Ssp(_))));
    }
}
