//! Bus signals: BusCreator bundles named signals into one vector, BusSelector takes named elements back
//! out. A bus's layout is a map from element name to width, or to a nested bus's map, usually kept in a
//! diagram variable (`variables: { "State": { "q": 3, "dq": 3 } }`, `elements: Var("State")`) so a
//! subsystem and the diagram around it share it.

use glide_core::kernel::KernelBuilder;
use glide_core::{
    Block, BlockDoc, BlockError, Check, Cx, Interface, Layout, Outputs, ParamDoc, ParamError,
    ParamValue, Params, PortDecl, PortDoc, Spanned, Width,
};

use crate::copy_of;

/// Deepest nesting of buses accepted.
const MAX_DEPTH: usize = 16;

/// One element of a bus layout, nested elements included: its path (`arm.q`), offset and width.
#[derive(Debug, Clone, PartialEq)]
pub struct Element {
    /// The element's name, nested names joined by `.`.
    pub path: String,
    /// Its first value's place in the bus vector.
    pub offset: usize,
    /// Its width.
    pub width: usize,
}

/// A bus layout: every element, each top-level one followed by its nested ones, and the total width.
#[derive(Debug, Clone, PartialEq)]
pub struct BusLayout {
    /// The elements, in order.
    pub elements: Vec<Element>,
    /// The top-level elements' indices in `elements`.
    pub top: Vec<usize>,
    /// The bus's width.
    pub width: usize,
}

impl BusLayout {
    /// The layout a map of element names to widths or nested maps describes.
    pub fn parse(v: &Spanned<ParamValue>) -> Result<BusLayout, String> {
        let mut l = BusLayout {
            elements: Vec::new(),
            top: Vec::new(),
            width: 0,
        };
        l.width = l.add(v, "", 0, 0)?;
        if l.top.is_empty() {
            return Err("a bus needs at least one element".into());
        }
        Ok(l)
    }

    /// Adds the elements of map `v` at `offset` under `prefix`; gives their total width.
    fn add(
        &mut self,
        v: &Spanned<ParamValue>,
        prefix: &str,
        offset: usize,
        depth: usize,
    ) -> Result<usize, String> {
        if depth > MAX_DEPTH {
            return Err(format!("buses nested deeper than {MAX_DEPTH}"));
        }
        let ParamValue::Map(items) = &v.value else {
            return Err(format!(
                "a bus layout is a map of element names to widths or nested layouts, such as {{\"q\": 3, \"dq\": 3}}; found {}",
                v.value.kind()
            ));
        };
        let mut at = offset;
        for (name, e) in items {
            if name.is_empty() || name.contains(['.', '/', '[', ']']) {
                return Err(format!(
                    "bus element name `{name}` must be non-empty without `.`, `/`, `[` or `]`"
                ));
            }
            let path = if prefix.is_empty() {
                name.clone()
            } else {
                format!("{prefix}.{name}")
            };
            if self.elements.iter().any(|x| x.path == path) {
                return Err(format!("bus element `{path}` appears twice"));
            }
            let idx = self.elements.len();
            if depth == 0 {
                self.top.push(idx);
            }
            self.elements.push(Element {
                path: path.clone(),
                offset: at,
                width: 0,
            });
            let w = match &e.value {
                ParamValue::Number(x) if *x >= 1.0 && x.fract() == 0.0 && *x <= 1e6 => *x as usize,
                ParamValue::Number(x) => {
                    return Err(format!(
                        "bus element `{path}` has width {x}; a width is a whole number from 1"
                    ));
                }
                ParamValue::Map(_) => self.add(e, &path, at, depth + 1)?,
                other => {
                    return Err(format!(
                        "bus element `{path}` must be a width or a nested layout, found {}",
                        other.kind()
                    ));
                }
            };
            self.elements[idx].width = w;
            at += w;
        }
        Ok(at - offset)
    }

    /// The element at `path`.
    pub fn find(&self, path: &str) -> Option<&Element> {
        self.elements.iter().find(|e| e.path == path)
    }
}

/// Reads the required `elements` layout.
fn layout(p: &Params) -> Result<BusLayout, ParamError> {
    let v = p.get("elements").ok_or_else(|| {
        ParamError::param(
            "elements",
            None,
            "is required: the bus layout, e.g. {\"q\": 3, \"dq\": 3}",
        )
    })?;
    BusLayout::parse(v).map_err(|m| ParamError::param("elements", Some(v.span), m))
}

/// Bundles its inputs, one per top-level element and named after it, into one bus vector.
#[derive(Debug, Clone)]
pub struct BusCreator {
    /// The bus layout.
    pub bus: BusLayout,
}

impl Block for BusCreator {
    fn interface(&self) -> Interface {
        let ins = self
            .bus
            .top
            .iter()
            .map(|&i| {
                let e = &self.bus.elements[i];
                PortDecl::input(&e.path, Width::Fixed(e.width), true)
            })
            .collect();
        Interface::new(
            ins,
            vec![PortDecl::output("y", Width::Fixed(self.bus.width))],
        )
    }

    fn configure(&self, _w: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(vec![self.bus.width]))
    }

    fn kernel(&self, kb: &mut KernelBuilder<'_>) {
        let mut k = 0;
        for i in 0..self.bus.top.len() {
            for e in 0..kb.input_widths()[i] {
                let u = kb.input(i, e);
                kb.output(0, k, copy_of(kb, u));
                k += 1;
            }
        }
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let y = y.port(0);
        for (i, &t) in self.bus.top.iter().enumerate() {
            let e = &self.bus.elements[t];
            y[e.offset..e.offset + e.width].copy_from_slice(cx.input(i));
        }
        Ok(())
    }
}

/// Takes named elements out of a bus: one output per selected element, named after it.
#[derive(Debug, Clone)]
pub struct BusSelector {
    /// The bus layout.
    pub bus: BusLayout,
    /// The selected elements' indices in the layout.
    pub select: Vec<usize>,
}

impl Block for BusSelector {
    fn interface(&self) -> Interface {
        let outs = self
            .select
            .iter()
            .map(|&i| {
                let e = &self.bus.elements[i];
                PortDecl::output(&e.path, Width::Fixed(e.width))
            })
            .collect();
        Interface::new(
            vec![PortDecl::input("bus", Width::Fixed(self.bus.width), true)],
            outs,
        )
    }

    fn configure(&self, _w: &[usize]) -> Result<Layout, String> {
        Ok(Layout::outputs(
            self.select
                .iter()
                .map(|&i| self.bus.elements[i].width)
                .collect(),
        ))
    }

    fn kernel(&self, kb: &mut KernelBuilder<'_>) {
        for (o, &i) in self.select.iter().enumerate() {
            let e = &self.bus.elements[i];
            for k in 0..e.width {
                let u = kb.input(0, e.offset + k);
                kb.output(o, k, copy_of(kb, u));
            }
        }
    }

    fn outputs(&self, cx: &Cx<'_>, y: &mut Outputs<'_>) -> Result<(), BlockError> {
        let u = cx.input(0);
        for (o, &i) in self.select.iter().enumerate() {
            let e = &self.bus.elements[i];
            y.port(o).copy_from_slice(&u[e.offset..e.offset + e.width]);
        }
        Ok(())
    }
}

fn elements_doc() -> ParamDoc {
    ParamDoc {
        name: "elements",
        kind: "map",
        default: "required",
        units: "",
        meaning: "the bus layout: element name to width or nested layout, e.g. {\"q\": 3, \"dq\": 3}",
        tunable: false,
        check: Check::Any,
    }
}

pub(crate) fn bus_creator_doc() -> BlockDoc {
    BlockDoc {
        category: "Routing",
        summary: "Bundles named signals into one bus (Simulink's Bus Creator): one input per top-level \
                  element of `elements`, named after it, each of its width; the output is their \
                  concatenation in layout order. Keep the layout in a diagram variable to share it with \
                  the BusSelectors and subsystems that read the bus.",
        params: vec![elements_doc()],
        inputs: vec![PortDoc {
            name: "<element>",
            width: "the element's",
            meaning: "one per element, named after it: the element's signal",
        }],
        outputs: vec![PortDoc {
            name: "y",
            width: "the bus's",
            meaning: "the bus",
        }],
        sample_time: "inherited",
        feedthrough: "all inputs",
        other_tunables: "",
    }
}

pub(crate) fn bus_selector_doc() -> BlockDoc {
    BlockDoc {
        category: "Routing",
        summary: "Takes named elements out of a bus (Simulink's Bus Selector): one output per entry of \
                  `select`, named after it (a nested element as `outer.inner`, a nested bus whole by its \
                  name).",
        params: vec![
            elements_doc(),
            ParamDoc {
                name: "select",
                kind: "list of strings",
                default: "every top-level element",
                units: "",
                meaning: "the elements to output, in order",
                tunable: false,
                check: Check::Any,
            },
        ],
        inputs: vec![PortDoc {
            name: "bus",
            width: "the bus's",
            meaning: "the bus",
        }],
        outputs: vec![PortDoc {
            name: "<selected element>",
            width: "the element's",
            meaning: "one per element, named after it: the element's signal",
        }],
        sample_time: "inherited",
        feedthrough: "yes",
        other_tunables: "",
    }
}

pub(crate) fn build_bus_creator(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    Ok(Box::new(BusCreator { bus: layout(p)? }))
}

pub(crate) fn build_bus_selector(p: &Params) -> Result<Box<dyn Block>, ParamError> {
    let bus = layout(p)?;
    let select = match p.strings("select")? {
        None => bus.top.clone(),
        Some(names) => {
            let mut out = Vec::with_capacity(names.len());
            for n in &names {
                let Some(i) = bus.elements.iter().position(|e| &e.path == n) else {
                    let known: Vec<&str> = bus.elements.iter().map(|e| e.path.as_str()).collect();
                    return Err(ParamError::param(
                        "select",
                        p.span("select"),
                        format!(
                            "the bus has no element `{n}`; its elements: {}",
                            known.join(", ")
                        ),
                    ));
                };
                if out.contains(&i) {
                    return Err(ParamError::param(
                        "select",
                        p.span("select"),
                        format!("`{n}` is selected twice"),
                    ));
                }
                out.push(i);
            }
            if out.is_empty() {
                return Err(ParamError::param(
                    "select",
                    p.span("select"),
                    "select at least one element",
                ));
            }
            out
        }
    };
    Ok(Box::new(BusSelector { bus, select }))
}
