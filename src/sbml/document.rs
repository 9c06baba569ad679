//! The SBML document as written: the elements the reader supports, their attributes with the
//! level's defaults filled in, and their MathML read (function calls inlined). Whatever the
//! reader does not support is refused here, at the element that uses it.
//!
//! Defaults by level (Level 3 makes these attributes required, and a missing one is an error):
//!
//! | attribute | Level 2 Version 4 | Level 3 |
//! |---|---|---|
//! | compartment `constant` | true | required |
//! | species `hasOnlySubstanceUnits`, `boundaryCondition`, `constant` | false | required |
//! | parameter `constant` | true | required |
//! | speciesReference `stoichiometry` | 1 | none: set by an initial assignment or rule |
//! | speciesReference `constant` | true (no rule can change it) | required |
//!
//! Units (`units`, `substanceUnits`, `sbml:units` on `<cn>` ...) are ignored: values are taken
//! as given. Elements of a package that the document declares `required="false"` (layout,
//! render, groups...) are skipped, since by that declaration they do not change the math; a
//! required package, and comp and fbc in any case, are refused.

use super::error::{Element, Location, Result, SbmlError};
use super::expr::{Expr, Name};
use super::mathml::{MATHML_NS, MathReader, location};
use roxmltree::{Document, Node};

/// Where a quantity's initial value comes from in the species' attributes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InitialQuantity {
    Amount(f64),
    Concentration(f64),
}

#[derive(Debug, Clone)]
pub struct Compartment {
    pub id: String,
    pub size: Option<f64>,
    pub constant: bool,
    pub at: Location,
}

#[derive(Debug, Clone)]
pub struct Species {
    pub id: String,
    pub compartment: String,
    pub initial: Option<InitialQuantity>,
    pub only_substance: bool,
    pub boundary: bool,
    pub constant: bool,
    pub at: Location,
}

#[derive(Debug, Clone)]
pub struct Parameter {
    pub id: String,
    pub value: Option<f64>,
    pub constant: bool,
    pub at: Location,
}

#[derive(Debug, Clone)]
pub struct SpeciesRef {
    /// An id makes the stoichiometry a symbol of the model (Level 3).
    pub id: Option<String>,
    pub species: String,
    pub stoichiometry: Option<f64>,
    pub constant: bool,
    pub at: Location,
}

#[derive(Debug, Clone)]
pub struct LocalParameter {
    pub id: String,
    pub value: f64,
    pub at: Location,
}

#[derive(Debug, Clone)]
pub struct Reaction {
    pub id: String,
    pub reactants: Vec<SpeciesRef>,
    pub products: Vec<SpeciesRef>,
    pub modifiers: Vec<(String, Location)>,
    pub rate: Expr<Name>,
    pub locals: Vec<LocalParameter>,
    pub at: Location,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RuleKind {
    Assignment,
    Rate,
}

#[derive(Debug, Clone)]
pub struct Rule {
    pub kind: RuleKind,
    pub variable: String,
    pub math: Expr<Name>,
    pub at: Location,
}

#[derive(Debug, Clone)]
pub struct InitialAssignment {
    pub symbol: String,
    pub math: Expr<Name>,
    pub at: Location,
}

/// A model as written, in document order.
#[derive(Debug, Clone, Default)]
pub struct Model {
    pub level: u32,
    pub version: u32,
    pub id: String,
    pub functions: Vec<(String, Location)>,
    pub compartments: Vec<Compartment>,
    pub species: Vec<Species>,
    pub parameters: Vec<Parameter>,
    pub reactions: Vec<Reaction>,
    pub rules: Vec<Rule>,
    pub initial_assignments: Vec<InitialAssignment>,
}

const SUPPORTED: [(u32, u32); 3] = [(2, 4), (3, 1), (3, 2)];
const SBML_NS_PREFIX: &str = "http://www.sbml.org/sbml/level";
const XHTML_NS: &str = "http://www.w3.org/1999/xhtml";

/// Parses the XML text and reads its model.
pub fn read_model(text: &str) -> Result<Model> {
    let doc = Document::parse(text).map_err(|e| {
        let pos = e.pos();
        // roxmltree's message ends with the position, which the error prints first.
        let message = e.to_string();
        let suffix = format!(" at {}:{}", pos.row, pos.col);
        SbmlError::Xml {
            message: message
                .strip_suffix(&suffix)
                .unwrap_or(&message)
                .to_string(),
            at: Location {
                line: pos.row,
                col: pos.col,
                offset: offset_of(text, pos.row, pos.col),
            },
        }
    })?;
    let root = doc.root_element();
    let ns = root.tag_name().namespace().unwrap_or("");
    if root.tag_name().name() != "sbml" || !ns.starts_with(SBML_NS_PREFIX) {
        return Err(SbmlError::NotSbml {
            message: format!(
                "the root element is <{}>{}, not SBML's <sbml>",
                root.tag_name().name(),
                if ns.is_empty() {
                    String::new()
                } else {
                    format!(" in namespace {ns}")
                }
            ),
            at: location(&doc, root),
        });
    }
    let reader = Reader {
        doc: &doc,
        core: ns,
        level: 0,
        version: 0,
    };
    reader.document(root)
}

/// The byte offset of a 1-based line and column (columns count characters).
fn offset_of(text: &str, line: u32, col: u32) -> usize {
    let start: usize = text
        .split_inclusive('\n')
        .take(line.saturating_sub(1) as usize)
        .map(str::len)
        .sum();
    let rest = &text[start.min(text.len())..];
    start
        + rest
            .char_indices()
            .nth(col.saturating_sub(1) as usize)
            .map_or(rest.len(), |(i, _)| i)
}

struct Reader<'a, 'input> {
    doc: &'a Document<'input>,
    /// The SBML core namespace of this level and version.
    core: &'a str,
    level: u32,
    version: u32,
}

fn element(node: Node, id: Option<&str>) -> Element {
    Element {
        tag: node.tag_name().name().to_string(),
        id: id.map(str::to_string),
    }
}

impl<'a, 'input> Reader<'a, 'input> {
    fn at(&self, node: Node) -> Location {
        location(self.doc, node)
    }

    fn unsupported(&self, node: Node, id: Option<&str>, feature: impl Into<String>) -> SbmlError {
        SbmlError::Unsupported {
            element: element(node, id),
            feature: feature.into(),
            at: self.at(node),
        }
    }

    fn invalid(&self, node: Node, id: Option<&str>, message: impl Into<String>) -> SbmlError {
        SbmlError::Invalid {
            element: element(node, id),
            message: message.into(),
            at: self.at(node),
        }
    }

    fn document(mut self, root: Node<'a, 'input>) -> Result<Model> {
        let number = |name: &str| -> Result<u32> {
            let v = root
                .attribute(name)
                .ok_or_else(|| self.invalid(root, None, format!("no '{name}' attribute")))?;
            v.trim()
                .parse()
                .map_err(|_| self.invalid(root, None, format!("{name}=\"{v}\" is not a number")))
        };
        let (level, version) = (number("level")?, number("version")?);
        if !SUPPORTED.contains(&(level, version)) {
            return Err(self.unsupported(
                root,
                None,
                format!(
                    "SBML Level {level} Version {version} (the reader takes Level 3 Versions 1 \
                     and 2, and Level 2 Version 4)"
                ),
            ));
        }
        let expected = format!("{SBML_NS_PREFIX}{level}/version{version}");
        if self.core != expected && self.core != format!("{expected}/core") {
            return Err(self.invalid(
                root,
                None,
                format!(
                    "namespace {} does not match level {level} version {version}",
                    self.core
                ),
            ));
        }
        (self.level, self.version) = (level, version);
        self.packages(root)?;
        let mut models = self
            .core_children(root)
            .filter(|n| n.tag_name().name() == "model");
        let Some(model) = models.next() else {
            return Err(self.invalid(root, None, "no <model>"));
        };
        self.model(model)
    }

    /// Refuses required packages (and comp and fbc, whatever they declare).
    fn packages(&self, root: Node) -> Result<()> {
        for ns in root.namespaces() {
            let uri = ns.uri();
            if uri == self.core
                || uri == MATHML_NS
                || uri == XHTML_NS
                || !uri.starts_with(SBML_NS_PREFIX)
            {
                continue;
            }
            let name = uri.trim_end_matches('/').rsplit('/').nth(1).unwrap_or(uri);
            let required = root.attribute((uri, "required"));
            if required == Some("true") || matches!(name, "comp" | "fbc") {
                return Err(self.unsupported(
                    root,
                    None,
                    format!(
                        "the SBML package '{name}' ({uri}{})",
                        if required == Some("true") {
                            ", required"
                        } else {
                            ""
                        }
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The element children in the core namespace; `notes` and `annotation` are left out.
    fn core_children(
        &self,
        node: Node<'a, 'input>,
    ) -> impl Iterator<Item = Node<'a, 'input>> + use<'a, 'input> {
        let core = self.core;
        node.children().filter(move |n| {
            n.is_element()
                && n.tag_name().namespace() == Some(core)
                && !matches!(n.tag_name().name(), "notes" | "annotation")
        })
    }

    /// The items of a `listOf...`, each of which must be a `<tag>`.
    fn items(&self, list: Node<'a, 'input>, tag: &str) -> Result<Vec<Node<'a, 'input>>> {
        let mut v = Vec::new();
        for item in self.core_children(list) {
            if item.tag_name().name() != tag {
                return Err(self.unsupported(
                    item,
                    item.attribute("id"),
                    format!(
                        "<{}> in <{}>",
                        item.tag_name().name(),
                        list.tag_name().name()
                    ),
                ));
            }
            v.push(item);
        }
        Ok(v)
    }

    fn model(&self, model: Node<'a, 'input>) -> Result<Model> {
        if model.has_attribute("conversionFactor") {
            return Err(self.unsupported(model, model.attribute("id"), "a conversion factor"));
        }
        let mut out = Model {
            level: self.level,
            version: self.version,
            id: model.attribute("id").unwrap_or("").to_string(),
            ..Model::default()
        };
        let mut math = MathReader::new(self.doc);
        let lists: Vec<Node> = self.core_children(model).collect();
        // Function definitions first: math anywhere may call them, and they may call each
        // other in any order.
        let mut defined = Vec::new();
        for list in lists
            .iter()
            .filter(|l| l.tag_name().name() == "listOfFunctionDefinitions")
        {
            for f in self.items(*list, "functionDefinition")? {
                let id = self.id(f)?;
                math.define(&element(f, Some(id)), id, self.math_child(f, id)?)?;
                out.functions.push((id.to_string(), self.at(f)));
                defined.push((f, id));
            }
        }
        for (f, id) in defined {
            math.check_function(&element(f, Some(id)), id)?;
        }
        for list in lists {
            match list.tag_name().name() {
                "listOfFunctionDefinitions" | "listOfUnitDefinitions" => {}
                // Level 2's types classify, and change no value.
                "listOfCompartmentTypes" | "listOfSpeciesTypes" => {}
                "listOfCompartments" => {
                    for c in self.items(list, "compartment")? {
                        out.compartments.push(self.compartment(c)?);
                    }
                }
                "listOfSpecies" => {
                    for s in self.items(list, "species")? {
                        out.species.push(self.species(s)?);
                    }
                }
                "listOfParameters" => {
                    for p in self.items(list, "parameter")? {
                        out.parameters.push(self.parameter(p)?);
                    }
                }
                "listOfInitialAssignments" => {
                    for ia in self.items(list, "initialAssignment")? {
                        let symbol = self.required(ia, None, "symbol")?;
                        let owner = element(ia, Some(symbol));
                        out.initial_assignments.push(InitialAssignment {
                            symbol: symbol.to_string(),
                            math: math.read(&owner, self.math_child(ia, symbol)?)?,
                            at: self.at(ia),
                        });
                    }
                }
                "listOfRules" => {
                    for rule in self.core_children(list) {
                        out.rules.push(self.rule(rule, &math)?);
                    }
                }
                "listOfReactions" => {
                    for r in self.items(list, "reaction")? {
                        out.reactions.push(self.reaction(r, &math)?);
                    }
                }
                "listOfEvents" => {
                    if let Some(event) = self.core_children(list).next() {
                        return Err(self.unsupported(event, event.attribute("id"), "an event"));
                    }
                }
                "listOfConstraints" => {
                    if let Some(c) = self.core_children(list).next() {
                        return Err(self.unsupported(c, None, "a constraint (not checked)"));
                    }
                }
                other => {
                    return Err(self.unsupported(list, None, format!("<{other}> in <model>")));
                }
            }
        }
        Ok(out)
    }

    fn id(&self, node: Node<'a, 'input>) -> Result<&'a str> {
        self.required(node, None, "id")
    }

    fn required(&self, node: Node<'a, 'input>, id: Option<&str>, name: &str) -> Result<&'a str> {
        node.attribute(name).map(str::trim).ok_or_else(|| {
            self.invalid(
                node,
                id.or(node.attribute("id")),
                format!("no '{name}' attribute"),
            )
        })
    }

    fn number(&self, node: Node, id: &str, name: &str) -> Result<Option<f64>> {
        match node.attribute(name) {
            None => Ok(None),
            Some(v) => v.trim().parse::<f64>().map(Some).map_err(|_| {
                self.invalid(node, Some(id), format!("{name}=\"{v}\" is not a number"))
            }),
        }
    }

    /// A boolean attribute: Level 3 requires it, Level 2 has `l2_default`.
    fn flag(&self, node: Node, id: &str, name: &str, l2_default: bool) -> Result<bool> {
        match node.attribute(name).map(str::trim) {
            Some("true" | "1") => Ok(true),
            Some("false" | "0") => Ok(false),
            Some(v) => Err(self.invalid(
                node,
                Some(id),
                format!("{name}=\"{v}\" is not true or false"),
            )),
            None if self.level == 2 => Ok(l2_default),
            None => Err(self.invalid(node, Some(id), format!("no '{name}' attribute"))),
        }
    }

    /// The `<math>` child of an element.
    fn math_child(&self, node: Node<'a, 'input>, id: &str) -> Result<Node<'a, 'input>> {
        node.children()
            .find(|n| n.is_element() && n.tag_name().name() == "math")
            .filter(|n| n.tag_name().namespace() == Some(MATHML_NS))
            .ok_or_else(|| self.unsupported(node, Some(id), "an element without MathML <math>"))
    }

    fn compartment(&self, node: Node<'a, 'input>) -> Result<Compartment> {
        let id = self.id(node)?;
        if let Some(d) = self.number(node, id, "spatialDimensions")?
            && d == 0.0
        {
            return Err(self.unsupported(node, Some(id), "a compartment of 0 dimensions"));
        }
        Ok(Compartment {
            id: id.to_string(),
            size: self.number(node, id, "size")?,
            constant: self.flag(node, id, "constant", true)?,
            at: self.at(node),
        })
    }

    fn species(&self, node: Node<'a, 'input>) -> Result<Species> {
        let id = self.id(node)?;
        if node.has_attribute("conversionFactor") {
            return Err(self.unsupported(node, Some(id), "a conversion factor"));
        }
        let amount = self.number(node, id, "initialAmount")?;
        let concentration = self.number(node, id, "initialConcentration")?;
        let initial = match (amount, concentration) {
            (Some(a), None) => Some(InitialQuantity::Amount(a)),
            (None, Some(c)) => Some(InitialQuantity::Concentration(c)),
            (None, None) => None,
            (Some(_), Some(_)) => {
                return Err(self.invalid(
                    node,
                    Some(id),
                    "both initialAmount and initialConcentration",
                ));
            }
        };
        Ok(Species {
            id: id.to_string(),
            compartment: self.required(node, Some(id), "compartment")?.to_string(),
            initial,
            only_substance: self.flag(node, id, "hasOnlySubstanceUnits", false)?,
            boundary: self.flag(node, id, "boundaryCondition", false)?,
            constant: self.flag(node, id, "constant", false)?,
            at: self.at(node),
        })
    }

    fn parameter(&self, node: Node<'a, 'input>) -> Result<Parameter> {
        let id = self.id(node)?;
        Ok(Parameter {
            id: id.to_string(),
            value: self.number(node, id, "value")?,
            constant: self.flag(node, id, "constant", true)?,
            at: self.at(node),
        })
    }

    fn rule(&self, node: Node<'a, 'input>, math: &MathReader) -> Result<Rule> {
        let kind = match node.tag_name().name() {
            "assignmentRule" => RuleKind::Assignment,
            "rateRule" => RuleKind::Rate,
            "algebraicRule" => return Err(self.unsupported(node, None, "an algebraic rule")),
            other => {
                return Err(self.unsupported(node, None, format!("<{other}> in <listOfRules>")));
            }
        };
        let variable = self.required(node, None, "variable")?;
        let owner = element(node, Some(variable));
        Ok(Rule {
            kind,
            variable: variable.to_string(),
            math: math.read(&owner, self.math_child(node, variable)?)?,
            at: self.at(node),
        })
    }

    fn reaction(&self, node: Node<'a, 'input>, math: &MathReader) -> Result<Reaction> {
        let id = self.id(node)?;
        if node.attribute("fast").map(str::trim) == Some("true") {
            return Err(self.unsupported(node, Some(id), "a fast reaction"));
        }
        let mut reactants = Vec::new();
        let mut products = Vec::new();
        let mut modifiers = Vec::new();
        let mut law = None;
        for child in self.core_children(node) {
            match child.tag_name().name() {
                "listOfReactants" => {
                    for sr in self.items(child, "speciesReference")? {
                        reactants.push(self.species_ref(sr)?);
                    }
                }
                "listOfProducts" => {
                    for sr in self.items(child, "speciesReference")? {
                        products.push(self.species_ref(sr)?);
                    }
                }
                "listOfModifiers" => {
                    for m in self.items(child, "modifierSpeciesReference")? {
                        let species = self.required(m, None, "species")?;
                        modifiers.push((species.to_string(), self.at(m)));
                    }
                }
                "kineticLaw" => law = Some(child),
                other => {
                    return Err(self.unsupported(
                        child,
                        Some(id),
                        format!("<{other}> in <reaction>"),
                    ));
                }
            }
        }
        let Some(law) = law else {
            return Err(self.unsupported(node, Some(id), "a reaction without a kinetic law"));
        };
        let mut locals = Vec::new();
        for list in self.core_children(law) {
            let tag = match list.tag_name().name() {
                "listOfLocalParameters" => "localParameter",
                "listOfParameters" => "parameter",
                "math" => continue,
                other => {
                    return Err(self.unsupported(
                        list,
                        Some(id),
                        format!("<{other}> in <kineticLaw>"),
                    ));
                }
            };
            for p in self.items(list, tag)? {
                let pid = self.id(p)?;
                let Some(value) = self.number(p, pid, "value")? else {
                    return Err(self.invalid(p, Some(pid), "a local parameter without a value"));
                };
                locals.push(LocalParameter {
                    id: pid.to_string(),
                    value,
                    at: self.at(p),
                });
            }
        }
        let owner = Element {
            tag: "reaction".into(),
            id: Some(id.to_string()),
        };
        Ok(Reaction {
            id: id.to_string(),
            reactants,
            products,
            modifiers,
            rate: math.read(&owner, self.math_child(law, id)?)?,
            locals,
            at: self.at(node),
        })
    }

    fn species_ref(&self, node: Node<'a, 'input>) -> Result<SpeciesRef> {
        let species = self.required(node, None, "species")?;
        let label = node.attribute("id").unwrap_or(species);
        if let Some(m) = self
            .core_children(node)
            .find(|n| n.tag_name().name() == "stoichiometryMath")
        {
            return Err(self.unsupported(m, Some(label), "<stoichiometryMath>"));
        }
        let stoichiometry = match self.number(node, label, "stoichiometry")? {
            None if self.level == 2 => Some(1.0),
            s => s,
        };
        Ok(SpeciesRef {
            id: node.attribute("id").map(str::to_string),
            species: species.to_string(),
            stoichiometry,
            constant: self.flag(node, label, "constant", true)?,
            at: self.at(node),
        })
    }
}
