//! `modelDescription.xml` of FMI 2.0 and 3.0: interfaces, variables (type, causality, variability, start,
//! unit), default experiment and the ModelStructure dependencies that give direct feedthrough.

use roxmltree::{Document, Node};

/// FMI major version.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Version {
    /// FMI 2.0.
    V2,
    /// FMI 3.0.
    V3,
}

/// A variable's type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarType {
    /// FMI 2 `Real` or FMI 3 `Float64`.
    Float64,
    /// FMI 3 `Float32`.
    Float32,
    /// FMI 2 `Integer`, FMI 3 `Int32` (and FMI 2 `Enumeration`).
    Int32,
    /// `Boolean`.
    Boolean,
    /// Anything Glide does not convert (strings, binaries, clocks, other integer widths).
    Other,
}

impl VarType {
    /// Whether Glide carries it as an f64 signal.
    pub fn numeric(self) -> bool {
        self != VarType::Other
    }
    /// Name as in the model description.
    pub fn name(self, v: Version) -> &'static str {
        match (self, v) {
            (VarType::Float64, Version::V2) => "Real",
            (VarType::Float64, Version::V3) => "Float64",
            (VarType::Float32, _) => "Float32",
            (VarType::Int32, Version::V2) => "Integer",
            (VarType::Int32, Version::V3) => "Int32",
            (VarType::Boolean, _) => "Boolean",
            (VarType::Other, _) => "other",
        }
    }
}

/// One model variable.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    /// Name.
    pub name: String,
    /// Value reference.
    pub vr: u32,
    /// Type.
    pub ty: VarType,
    /// `parameter`, `calculatedParameter`, `input`, `output`, `local`, `independent`, `structuralParameter`.
    pub causality: String,
    /// `constant`, `fixed`, `tunable`, `discrete`, `continuous`.
    pub variability: String,
    /// Start value as written.
    pub start: Option<String>,
    /// Unit, if declared.
    pub unit: Option<String>,
    /// Description.
    pub description: Option<String>,
    /// For a state derivative: the index (into `variables`) of the state it is the derivative of.
    pub derivative_of: Option<usize>,
}

/// The interface an FMU offers.
#[derive(Clone, Debug, PartialEq)]
pub struct Interface {
    /// The library's base name.
    pub model_identifier: String,
    /// `canBeInstantiatedOnlyOncePerProcess`.
    pub once_per_process: bool,
    /// Co-simulation: `canHandleVariableCommunicationStepSize`.
    pub variable_step: bool,
}

/// `DefaultExperiment`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Experiment {
    /// Start time.
    pub start: Option<f64>,
    /// Stop time.
    pub stop: Option<f64>,
    /// Relative tolerance.
    pub tolerance: Option<f64>,
    /// Step size.
    pub step: Option<f64>,
}

/// An unknown of the ModelStructure (output, derivative) and what it depends on: `None` for all inputs and
/// states (no `dependencies` attribute), else indices into `variables`.
#[derive(Clone, Debug, PartialEq)]
pub struct Unknown {
    /// Index into `variables`.
    pub index: usize,
    /// Dependencies.
    pub deps: Option<Vec<usize>>,
}

/// A parsed model description.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelDescription {
    /// FMI version.
    pub version: Version,
    /// `fmiVersion` as written.
    pub fmi_version: String,
    /// Model name.
    pub model_name: String,
    /// FMI 2 `guid` or FMI 3 `instantiationToken`.
    pub token: String,
    /// Description.
    pub description: Option<String>,
    /// Generation tool.
    pub generator: Option<String>,
    /// Model exchange, if offered.
    pub model_exchange: Option<Interface>,
    /// Co-simulation, if offered.
    pub co_simulation: Option<Interface>,
    /// Variables, document order.
    pub variables: Vec<Variable>,
    /// Default experiment.
    pub experiment: Experiment,
    /// Outputs.
    pub outputs: Vec<Unknown>,
    /// Continuous-state derivatives (document order = state order).
    pub derivatives: Vec<Unknown>,
    /// Number of event indicators.
    pub n_event_indicators: usize,
}

fn attr(n: Node<'_, '_>, k: &str) -> Option<String> {
    n.attribute(k).map(str::to_string)
}

fn flag(n: Node<'_, '_>, k: &str) -> bool {
    n.attribute(k) == Some("true")
}

fn line_of(doc: &Document<'_>, n: Node<'_, '_>) -> String {
    let p = doc.text_pos_at(n.range().start);
    format!("line {}", p.row)
}

impl ModelDescription {
    /// Parses the XML text.
    pub fn parse(text: &str) -> Result<ModelDescription, String> {
        let doc = Document::parse(text).map_err(|e| format!("malformed XML: {e}"))?;
        let root = doc.root_element();
        if root.tag_name().name() != "fmiModelDescription" {
            return Err(format!(
                "the root element is <{}>, not <fmiModelDescription>",
                root.tag_name().name()
            ));
        }
        let fmi_version = attr(root, "fmiVersion").ok_or("no fmiVersion attribute")?;
        let version = if fmi_version.starts_with("2.") {
            Version::V2
        } else if fmi_version.starts_with("3.") {
            Version::V3
        } else {
            return Err(format!(
                "fmiVersion \"{fmi_version}\" is not supported (FMI 2.0 and 3.0 are)"
            ));
        };
        let token_key = if version == Version::V2 {
            "guid"
        } else {
            "instantiationToken"
        };
        let token = attr(root, token_key).ok_or_else(|| format!("no {token_key} attribute"))?;
        let interface = |tag: &str| -> Result<Option<Interface>, String> {
            match root.children().find(|c| c.has_tag_name(tag)) {
                None => Ok(None),
                Some(n) => Ok(Some(Interface {
                    model_identifier: attr(n, "modelIdentifier").ok_or_else(|| {
                        format!("<{tag}> has no modelIdentifier ({})", line_of(&doc, n))
                    })?,
                    once_per_process: flag(n, "canBeInstantiatedOnlyOncePerProcess"),
                    variable_step: flag(n, "canHandleVariableCommunicationStepSize"),
                })),
            }
        };
        let model_exchange = interface("ModelExchange")?;
        let co_simulation = interface("CoSimulation")?;
        if model_exchange.is_none() && co_simulation.is_none() {
            return Err("the FMU offers neither ModelExchange nor CoSimulation".into());
        }
        let mut experiment = Experiment::default();
        if let Some(e) = root
            .children()
            .find(|c| c.has_tag_name("DefaultExperiment"))
        {
            let num = |k: &str| -> Result<Option<f64>, String> {
                match e.attribute(k) {
                    None => Ok(None),
                    Some(v) => v
                        .trim()
                        .parse()
                        .map(Some)
                        .map_err(|_| format!("DefaultExperiment {k}=\"{v}\" is not a number")),
                }
            };
            experiment = Experiment {
                start: num("startTime")?,
                stop: num("stopTime")?,
                tolerance: num("tolerance")?,
                step: num("stepSize")?,
            };
        }
        let mv = root
            .children()
            .find(|c| c.has_tag_name("ModelVariables"))
            .ok_or("no <ModelVariables>")?;
        let mut variables = Vec::new();
        // FMI 3 refers to variables by value reference; FMI 2 by 1-based index.
        let mut deriv_of_vr: Vec<(usize, u32)> = Vec::new();
        let mut deriv_of_idx: Vec<(usize, usize)> = Vec::new();
        for v in mv.children().filter(|c| c.is_element()) {
            let (ty, typed) = match version {
                Version::V2 => {
                    if !v.has_tag_name("ScalarVariable") {
                        continue;
                    }
                    let typed = v.children().find(|c| c.is_element()).ok_or_else(|| {
                        format!(
                            "a ScalarVariable without a type element ({})",
                            line_of(&doc, v)
                        )
                    })?;
                    let ty = match typed.tag_name().name() {
                        "Real" => VarType::Float64,
                        "Integer" | "Enumeration" => VarType::Int32,
                        "Boolean" => VarType::Boolean,
                        _ => VarType::Other,
                    };
                    (ty, typed)
                }
                Version::V3 => {
                    let ty = match v.tag_name().name() {
                        "Float64" => VarType::Float64,
                        "Float32" => VarType::Float32,
                        "Int32" | "Enumeration" => VarType::Int32,
                        "Boolean" => VarType::Boolean,
                        _ => VarType::Other,
                    };
                    if v.attribute("dimensions").is_some()
                        || v.children().any(|c| c.has_tag_name("Dimension"))
                    {
                        (VarType::Other, v)
                    } else {
                        (ty, v)
                    }
                }
            };
            let name = attr(v, "name")
                .ok_or_else(|| format!("a variable without a name ({})", line_of(&doc, v)))?;
            let vr: u32 = v
                .attribute("valueReference")
                .and_then(|s| s.trim().parse().ok())
                .ok_or_else(|| {
                    format!(
                        "variable `{name}` has no valid valueReference ({})",
                        line_of(&doc, v)
                    )
                })?;
            let causality = attr(v, "causality").unwrap_or_else(|| "local".into());
            let variability = attr(v, "variability").unwrap_or_else(|| {
                if matches!(ty, VarType::Float64 | VarType::Float32) {
                    "continuous".into()
                } else {
                    "discrete".into()
                }
            });
            if let Some(d) = typed.attribute("derivative") {
                let d: usize = d.trim().parse().map_err(|_| {
                    format!("variable `{name}`: derivative=\"{d}\" is not an index")
                })?;
                match version {
                    Version::V2 => deriv_of_idx.push((variables.len(), d)),
                    Version::V3 => deriv_of_vr.push((variables.len(), d as u32)),
                }
            }
            variables.push(Variable {
                name,
                vr,
                ty,
                causality,
                variability,
                start: attr(typed, "start"),
                unit: attr(typed, "unit").or_else(|| attr(typed, "declaredType")),
                description: attr(v, "description"),
                derivative_of: None,
            });
        }
        for (i, d) in deriv_of_idx {
            if d == 0 || d > variables.len() {
                return Err(format!(
                    "variable `{}`: derivative index {d} is out of range",
                    variables[i].name
                ));
            }
            variables[i].derivative_of = Some(d - 1);
        }
        for (i, vr) in deriv_of_vr {
            let k = variables.iter().position(|v| v.vr == vr).ok_or_else(|| {
                format!(
                    "variable `{}`: derivative of unknown value reference {vr}",
                    variables[i].name
                )
            })?;
            variables[i].derivative_of = Some(k);
        }
        let ms = root.children().find(|c| c.has_tag_name("ModelStructure"));
        let mut outputs = Vec::new();
        let mut derivatives = Vec::new();
        let mut n_event_indicators = 0;
        let find_vr = |vr: u32| variables.iter().position(|v| v.vr == vr);
        if let Some(ms) = ms {
            let deps_of = |n: Node<'_, '_>| -> Result<Option<Vec<usize>>, String> {
                let Some(d) = n.attribute("dependencies") else {
                    return Ok(None);
                };
                let mut out = Vec::new();
                for tok in d.split_whitespace() {
                    let k: usize = tok
                        .parse()
                        .map_err(|_| format!("dependencies=\"{d}\": `{tok}` is not a number"))?;
                    let idx = match version {
                        Version::V2 => k.checked_sub(1).filter(|&i| i < variables.len()),
                        Version::V3 => find_vr(k as u32),
                    }
                    .ok_or_else(|| format!("dependencies=\"{d}\": `{tok}` names no variable"))?;
                    out.push(idx);
                }
                Ok(Some(out))
            };
            let unknown = |n: Node<'_, '_>| -> Result<Unknown, String> {
                let index = match version {
                    Version::V2 => n
                        .attribute("index")
                        .and_then(|s| s.trim().parse::<usize>().ok())
                        .and_then(|k| k.checked_sub(1))
                        .filter(|&i| i < variables.len()),
                    Version::V3 => n
                        .attribute("valueReference")
                        .and_then(|s| s.trim().parse::<u32>().ok())
                        .and_then(find_vr),
                }
                .ok_or_else(|| {
                    format!(
                        "a ModelStructure entry names no variable ({})",
                        line_of(&doc, n)
                    )
                })?;
                Ok(Unknown {
                    index,
                    deps: deps_of(n)?,
                })
            };
            match version {
                Version::V2 => {
                    for sec in ms.children().filter(|c| c.is_element()) {
                        for u in sec.children().filter(|c| c.has_tag_name("Unknown")) {
                            match sec.tag_name().name() {
                                "Outputs" => outputs.push(unknown(u)?),
                                "Derivatives" => derivatives.push(unknown(u)?),
                                _ => {}
                            }
                        }
                    }
                    n_event_indicators = root
                        .attribute("numberOfEventIndicators")
                        .and_then(|s| s.trim().parse().ok())
                        .unwrap_or(0);
                }
                Version::V3 => {
                    for u in ms.children().filter(|c| c.is_element()) {
                        match u.tag_name().name() {
                            "Output" => outputs.push(unknown(u)?),
                            "ContinuousStateDerivative" => derivatives.push(unknown(u)?),
                            "EventIndicator" => n_event_indicators += 1,
                            _ => {}
                        }
                    }
                }
            }
        }
        for d in &derivatives {
            if variables[d.index].derivative_of.is_none() {
                return Err(format!(
                    "the state derivative `{}` does not say which state it is the derivative of",
                    variables[d.index].name
                ));
            }
        }
        Ok(ModelDescription {
            version,
            fmi_version,
            model_name: attr(root, "modelName").unwrap_or_default(),
            token,
            description: attr(root, "description"),
            generator: attr(root, "generationTool"),
            model_exchange,
            co_simulation,
            variables,
            experiment,
            outputs,
            derivatives,
            n_event_indicators,
        })
    }

    /// A variable by name.
    pub fn variable(&self, name: &str) -> Option<usize> {
        self.variables.iter().position(|v| v.name == name)
    }

    /// Indices of the numeric inputs, document order.
    pub fn inputs(&self) -> Vec<usize> {
        (0..self.variables.len())
            .filter(|&i| self.variables[i].causality == "input" && self.variables[i].ty.numeric())
            .collect()
    }

    /// Indices of the numeric outputs: the ModelStructure's, else every variable with causality output.
    pub fn output_vars(&self) -> Vec<usize> {
        let all: Vec<usize> = (0..self.variables.len())
            .filter(|&i| self.variables[i].causality == "output" && self.variables[i].ty.numeric())
            .collect();
        all
    }

    /// Whether output `out` (a variable index) depends directly on input `inp` (a variable index): from its
    /// ModelStructure entry (no `dependencies` attribute: on everything); an output the structure does not
    /// list is taken to depend on everything.
    pub fn depends(&self, out: usize, inp: usize) -> bool {
        match self.outputs.iter().find(|u| u.index == out) {
            None => true,
            Some(Unknown { deps: None, .. }) => true,
            Some(Unknown { deps: Some(d), .. }) => d.contains(&inp),
        }
    }

    /// The platforms of the binaries in an FMU's file list (`binaries/<platform>/...`).
    pub fn platforms(names: &[String]) -> Vec<String> {
        let mut p: Vec<String> = names
            .iter()
            .filter_map(|n| n.strip_prefix("binaries/"))
            .filter_map(|r| r.split_once('/').map(|(a, _)| a.to_string()))
            .filter(|a| !a.is_empty())
            .collect();
        p.sort();
        p.dedup();
        p
    }
}
