//! A [`Model`] as written to an [`OdeSystem`] with SBML's meaning. How each symbol is
//! classified, in this order of precedence:
//!
//! 1. the target of an assignment rule: an assignment ([`Source::Rule`]);
//! 2. the target of a rate rule: a state;
//! 3. a species that reactions change (a reactant or product, neither `boundaryCondition` nor
//!    `constant`): a state holding its amount, `d amount / dt = Σ stoichiometry × rate`;
//! 4. the target of an initial assignment, and nothing else changes it: an assignment of its
//!    value at `t = 0` ([`Source::InitialValue`], constant for the run). Such a species, and
//!    one given by its initial concentration in a compartment whose size varies, holds its
//!    amount: that is what stays constant when nothing changes a species;
//! 5. otherwise: a param with the value of its attribute (`size`, `value`, `initialAmount` or
//!    `initialConcentration`, `stoichiometry`). A parameter or compartment with
//!    `constant="false"` stays a param: without events nothing else can change it.
//!
//! A compartment may vary (by a rule): a species that reactions change keeps its amount as
//! state, so its concentration `n / V(t)` follows the size, as SBML means.
//!
//! A rule on a species acts on its concentration, or on its amount where it has only
//! substance units, and the species' variable then holds that quantity; an initial assignment
//! gives the same quantity, converted to what the variable holds.
//! Initial values at `t = 0` come from the attributes, overridden by initial assignments, with
//! assignment rules holding at `t = 0` as at any time: all of them are evaluated in dependency
//! order (substituted into one another) so that each state's initial value is an expression of
//! the params; a cycle is an error.

use super::document::{InitialAssignment, InitialQuantity, Model, Rule, RuleKind, SpeciesRef};
use super::error::{Element, Location, Result, SbmlError};
use super::expr::{BinOp, Expr, Name, UnOp, Var};
use super::order::order_assignments;
use super::system::{Assignment, Kind, OdeSystem, Origin, Param, Quantity, Source, State, Symbol};
use std::collections::HashMap;

mod initial;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Entity {
    Compartment(usize),
    Species(usize),
    Parameter(usize),
    Reaction(usize),
    /// Reaction, products (true) or reactants, position.
    SpeciesRef(usize, bool, usize),
    Function,
}

/// How a state or assignment is defined, before its expression is resolved.
#[derive(Debug, Clone, Copy)]
enum Definition<'m> {
    Rule(&'m Rule),
    Reactions,
    Initial(&'m str),
    Rate(usize),
}

struct Flattener<'m> {
    model: &'m Model,
    names: HashMap<&'m str, Entity>,
    rules: HashMap<&'m str, &'m Rule>,
    initial: HashMap<&'m str, &'m InitialAssignment>,
    /// The variable of each symbol (reactions: their rate) and what it holds.
    vars: HashMap<&'m str, (Var, Quantity)>,
    states: Vec<(&'m str, Quantity, Definition<'m>)>,
    params: Vec<Param>,
    assigned: Vec<(&'m str, Quantity, Source, Definition<'m>)>,
    /// Values at `t = 0` (in the quantity the variable holds), as expressions of the params.
    init_memo: HashMap<&'m str, Expr>,
    visiting: Vec<&'m str>,
}

/// Flattens a model read by [`super::document::read_model`].
pub fn flatten(model: &Model) -> Result<OdeSystem> {
    let mut f = Flattener {
        model,
        names: HashMap::new(),
        rules: HashMap::new(),
        initial: HashMap::new(),
        vars: HashMap::new(),
        states: Vec::new(),
        params: Vec::new(),
        assigned: Vec::new(),
        init_memo: HashMap::new(),
        visiting: Vec::new(),
    };
    f.namespace()?;
    f.references()?;
    f.rules_and_assignments()?;
    f.classify()?;
    f.system()
}

fn invalid(tag: &str, id: &str, at: Location, message: impl Into<String>) -> SbmlError {
    SbmlError::Invalid {
        element: Element {
            tag: tag.into(),
            id: Some(id.into()),
        },
        message: message.into(),
        at,
    }
}

fn rule_tag(rule: &Rule) -> &'static str {
    match rule.kind {
        RuleKind::Assignment => "assignmentRule",
        RuleKind::Rate => "rateRule",
    }
}

/// `v` (holding `from`) as `to`, in a compartment of size `size`.
fn convert(
    v: Expr,
    from: Quantity,
    to: Quantity,
    size: impl FnOnce() -> Result<Expr>,
) -> Result<Expr> {
    Ok(match (from, to) {
        (Quantity::Amount, Quantity::Concentration) => Expr::binary(BinOp::Div, v, size()?),
        (Quantity::Concentration, Quantity::Amount) => Expr::binary(BinOp::Mul, v, size()?),
        _ => v,
    })
}

impl<'m> Flattener<'m> {
    fn species_ref(&self, r: usize, product: bool, k: usize) -> &'m SpeciesRef {
        let reaction = &self.model.reactions[r];
        if product {
            &reaction.products[k]
        } else {
            &reaction.reactants[k]
        }
    }

    /// Every symbol with a value, in document order of kind: compartments, species,
    /// parameters, species references.
    fn symbols(&self) -> Vec<(&'m str, Entity, Location)> {
        let m = self.model;
        let mut v: Vec<(&'m str, Entity, Location)> = Vec::new();
        v.extend(
            m.compartments
                .iter()
                .enumerate()
                .map(|(i, c)| (c.id.as_str(), Entity::Compartment(i), c.at)),
        );
        v.extend(
            m.species
                .iter()
                .enumerate()
                .map(|(i, s)| (s.id.as_str(), Entity::Species(i), s.at)),
        );
        v.extend(
            m.parameters
                .iter()
                .enumerate()
                .map(|(i, p)| (p.id.as_str(), Entity::Parameter(i), p.at)),
        );
        for (r, reaction) in m.reactions.iter().enumerate() {
            for (product, list) in [(false, &reaction.reactants), (true, &reaction.products)] {
                for (k, sr) in list.iter().enumerate() {
                    if let Some(id) = &sr.id {
                        v.push((id.as_str(), Entity::SpeciesRef(r, product, k), sr.at));
                    }
                }
            }
        }
        v
    }

    fn namespace(&mut self) -> Result<()> {
        let m = self.model;
        let mut all: Vec<(&'m str, Entity, Location, &str)> = Vec::new();
        all.extend(
            m.functions
                .iter()
                .map(|(id, at)| (id.as_str(), Entity::Function, *at, "functionDefinition")),
        );
        for (id, e, at) in self.symbols() {
            let tag = match e {
                Entity::Compartment(_) => "compartment",
                Entity::Species(_) => "species",
                Entity::Parameter(_) => "parameter",
                _ => "speciesReference",
            };
            all.push((id, e, at, tag));
        }
        all.extend(
            m.reactions
                .iter()
                .enumerate()
                .map(|(i, r)| (r.id.as_str(), Entity::Reaction(i), r.at, "reaction")),
        );
        for (id, e, at, tag) in all {
            if self.names.insert(id, e).is_some() {
                return Err(invalid(tag, id, at, format!("the id '{id}' is used twice")));
            }
        }
        Ok(())
    }

    fn references(&self) -> Result<()> {
        for s in &self.model.species {
            if !matches!(
                self.names.get(s.compartment.as_str()),
                Some(Entity::Compartment(_))
            ) {
                return Err(invalid(
                    "species",
                    &s.id,
                    s.at,
                    format!("'{}' is no compartment", s.compartment),
                ));
            }
        }
        for r in &self.model.reactions {
            let refs = r
                .reactants
                .iter()
                .chain(&r.products)
                .map(|sr| (sr.species.as_str(), sr.at));
            for (species, at) in refs.chain(r.modifiers.iter().map(|(s, at)| (s.as_str(), *at))) {
                if !matches!(self.names.get(species), Some(Entity::Species(_))) {
                    return Err(invalid(
                        "reaction",
                        &r.id,
                        at,
                        format!("'{species}' is no species"),
                    ));
                }
            }
            let mut seen = HashMap::new();
            for p in &r.locals {
                if seen.insert(p.id.as_str(), ()).is_some() {
                    return Err(invalid(
                        "localParameter",
                        &p.id,
                        p.at,
                        "a local parameter defined twice",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Whether the target of a rule may vary (`Ok(None)`), or why not.
    fn constant_target(&self, entity: Entity) -> Option<&'static str> {
        let m = self.model;
        match entity {
            Entity::Compartment(i) if m.compartments[i].constant => Some("a constant compartment"),
            Entity::Species(i) if m.species[i].constant => Some("a constant species"),
            Entity::Parameter(i) if m.parameters[i].constant => Some("a constant parameter"),
            Entity::SpeciesRef(r, p, k) if self.species_ref(r, p, k).constant => {
                Some("a constant species reference")
            }
            _ => None,
        }
    }

    fn rules_and_assignments(&mut self) -> Result<()> {
        for rule in &self.model.rules {
            let (tag, id) = (rule_tag(rule), rule.variable.as_str());
            let Some(&entity) = self.names.get(id) else {
                return Err(invalid(tag, id, rule.at, format!("'{id}' is not defined")));
            };
            match entity {
                Entity::Reaction(_) | Entity::Function => {
                    return Err(invalid(
                        tag,
                        id,
                        rule.at,
                        format!("'{id}' cannot be the variable of a rule"),
                    ));
                }
                _ => {}
            }
            if let Some(what) = self.constant_target(entity) {
                return Err(invalid(
                    tag,
                    id,
                    rule.at,
                    format!("a rule cannot change {what}"),
                ));
            }
            if self.rules.insert(id, rule).is_some() {
                return Err(invalid(tag, id, rule.at, format!("'{id}' has two rules")));
            }
        }
        for ia in &self.model.initial_assignments {
            let id = ia.symbol.as_str();
            match self.names.get(id) {
                None => {
                    return Err(invalid(
                        "initialAssignment",
                        id,
                        ia.at,
                        format!("'{id}' is not defined"),
                    ));
                }
                Some(Entity::Reaction(_) | Entity::Function) => {
                    return Err(invalid(
                        "initialAssignment",
                        id,
                        ia.at,
                        format!("'{id}' has no initial value to assign"),
                    ));
                }
                _ => {}
            }
            if self
                .rules
                .get(id)
                .is_some_and(|r| r.kind == RuleKind::Assignment)
            {
                return Err(invalid(
                    "initialAssignment",
                    id,
                    ia.at,
                    format!("'{id}' also has an assignment rule"),
                ));
            }
            if self.initial.insert(id, ia).is_some() {
                return Err(invalid(
                    "initialAssignment",
                    id,
                    ia.at,
                    format!("'{id}' has two initial assignments"),
                ));
            }
        }
        Ok(())
    }

    /// The species the reactions change.
    fn changed_by_reactions(&self) -> Result<Vec<bool>> {
        let mut changed = vec![false; self.model.species.len()];
        for r in &self.model.reactions {
            for sr in r.reactants.iter().chain(&r.products) {
                let Some(Entity::Species(i)) = self.names.get(sr.species.as_str()).copied() else {
                    unreachable!("checked by references()");
                };
                let s = &self.model.species[i];
                if s.boundary || s.constant {
                    continue;
                }
                if let Some(rule) = self.rules.get(s.id.as_str()) {
                    return Err(invalid(
                        rule_tag(rule),
                        &s.id,
                        rule.at,
                        format!(
                            "species '{}' is changed by reaction '{}' and by a rule (a species \
                             that rules set must have boundaryCondition=\"true\")",
                            s.id, r.id
                        ),
                    ));
                }
                changed[i] = true;
            }
        }
        Ok(changed)
    }

    /// What the variable of a symbol holds when a rule or initial assignment defines it.
    fn math_quantity(&self, entity: Entity) -> Quantity {
        match entity {
            Entity::Species(i) if self.model.species[i].only_substance => Quantity::Amount,
            Entity::Species(_) => Quantity::Concentration,
            _ => Quantity::Value,
        }
    }

    /// The attribute value of a symbol, and what it measures.
    fn attribute(&self, entity: Entity) -> Option<(f64, Quantity, Origin)> {
        let m = self.model;
        match entity {
            Entity::Compartment(i) => m.compartments[i]
                .size
                .map(|v| (v, Quantity::Value, Origin::Compartment)),
            Entity::Parameter(i) => m.parameters[i]
                .value
                .map(|v| (v, Quantity::Value, Origin::Parameter)),
            Entity::Species(i) => m.species[i].initial.map(|q| match q {
                InitialQuantity::Amount(v) => (v, Quantity::Amount, Origin::Species),
                InitialQuantity::Concentration(v) => (v, Quantity::Concentration, Origin::Species),
            }),
            Entity::SpeciesRef(r, p, k) => self
                .species_ref(r, p, k)
                .stoichiometry
                .map(|v| (v, Quantity::Value, Origin::SpeciesReference)),
            Entity::Reaction(_) | Entity::Function => None,
        }
    }

    fn classify(&mut self) -> Result<()> {
        let changed = self.changed_by_reactions()?;
        for (id, entity, at) in self.symbols() {
            let math_quantity = self.math_quantity(entity);
            let (var, quantity) = if let Some(&rule) = self.rules.get(id) {
                match rule.kind {
                    RuleKind::Assignment => {
                        self.assigned.push((
                            id,
                            math_quantity,
                            Source::Rule,
                            Definition::Rule(rule),
                        ));
                        (Var::Assigned(self.assigned.len() as u32 - 1), math_quantity)
                    }
                    RuleKind::Rate => {
                        self.states
                            .push((id, math_quantity, Definition::Rule(rule)));
                        (Var::State(self.states.len() as u32 - 1), math_quantity)
                    }
                }
            } else if let Entity::Species(i) = entity
                && changed[i]
            {
                self.states
                    .push((id, Quantity::Amount, Definition::Reactions));
                (Var::State(self.states.len() as u32 - 1), Quantity::Amount)
            } else if let Entity::Species(_) = entity
                && (self.initial.contains_key(id) || self.concentration_in_varying(entity))
            {
                // A species that nothing changes keeps its amount, whatever its compartment's
                // size does (cases 00926, 01117).
                self.assigned.push((
                    id,
                    Quantity::Amount,
                    Source::InitialValue,
                    Definition::Initial(id),
                ));
                (
                    Var::Assigned(self.assigned.len() as u32 - 1),
                    Quantity::Amount,
                )
            } else if self.initial.contains_key(id) {
                self.assigned.push((
                    id,
                    math_quantity,
                    Source::InitialValue,
                    Definition::Initial(id),
                ));
                (Var::Assigned(self.assigned.len() as u32 - 1), math_quantity)
            } else if let Some((value, quantity, origin)) = self.attribute(entity) {
                self.params.push(Param {
                    id: id.to_string(),
                    value,
                    origin,
                    quantity,
                });
                (Var::Param(self.params.len() as u32 - 1), quantity)
            } else {
                let tag = match entity {
                    Entity::Compartment(_) => "compartment",
                    Entity::Species(_) => "species",
                    Entity::Parameter(_) => "parameter",
                    _ => "speciesReference",
                };
                return Err(invalid(
                    tag,
                    id,
                    at,
                    "no value: neither an attribute, an initial assignment nor a rule gives one",
                ));
            };
            self.vars.insert(id, (var, quantity));
        }
        for (r, reaction) in self.model.reactions.iter().enumerate() {
            self.assigned.push((
                &reaction.id,
                Quantity::Value,
                Source::Reaction,
                Definition::Rate(r),
            ));
            self.vars.insert(
                &reaction.id,
                (
                    Var::Assigned(self.assigned.len() as u32 - 1),
                    Quantity::Value,
                ),
            );
        }
        Ok(())
    }

    /// Whether a species is given by its initial concentration in a compartment whose size
    /// varies (classified before the species).
    fn concentration_in_varying(&self, entity: Entity) -> bool {
        let Entity::Species(i) = entity else {
            return false;
        };
        let species = &self.model.species[i];
        let varies = match self.vars[species.compartment.as_str()].0 {
            Var::State(_) => true,
            Var::Assigned(j) => self.assigned[j as usize].2 == Source::Rule,
            Var::Param(_) => false,
        };
        varies && matches!(species.initial, Some(InitialQuantity::Concentration(_)))
    }

    fn locals(&self, r: usize) -> HashMap<&'m str, f64> {
        self.model.reactions[r]
            .locals
            .iter()
            .map(|p| (p.id.as_str(), p.value))
            .collect()
    }

    fn entity_of(
        &self,
        name: &Name,
        locals: &HashMap<&'m str, f64>,
    ) -> Result<Option<Entity>, SbmlError> {
        if locals.contains_key(name.id.as_str()) {
            return Ok(None);
        }
        match self.names.get(name.id.as_str()) {
            Some(Entity::Function) => Err(invalid(
                "ci",
                &name.id,
                name.at,
                "a function definition used as a value",
            )),
            Some(&e) => Ok(Some(e)),
            None => Err(invalid(
                "ci",
                &name.id,
                name.at,
                format!("'{}' is not defined", name.id),
            )),
        }
    }

    /// What a name in math reads, given the value of each symbol (as the quantity its variable
    /// holds) and of each compartment's size.
    fn read(
        &self,
        name: &Name,
        locals: &HashMap<&'m str, f64>,
        held: &mut dyn FnMut(&Self, &'m str) -> Result<Expr>,
    ) -> Result<Expr> {
        let Some(entity) = self.entity_of(name, locals)? else {
            return Ok(Expr::Num(locals[name.id.as_str()]));
        };
        let (id, _) = self.names.get_key_value(name.id.as_str()).expect("known");
        let v = held(self, id)?;
        let Entity::Species(i) = entity else {
            return Ok(v);
        };
        let species = &self.model.species[i];
        let from = self.vars[*id].1;
        let compartment = species.compartment.as_str();
        convert(v, from, self.math_quantity(entity), || {
            held(self, compartment)
        })
    }

    /// An expression at run time.
    fn resolve(&self, math: &Expr<Name>, locals: &HashMap<&'m str, f64>) -> Result<Expr> {
        let mut held = |f: &Self, id: &'m str| Ok(Expr::Var(f.vars[id].0));
        math.try_map(&mut |name| self.read(name, locals, &mut held))
            .map(Expr::into_f64)
    }

    /// The rate of a species that reactions change.
    fn reaction_rate(&self, species: &str) -> Result<Expr> {
        let mut rate: Option<Expr> = None;
        for reaction in &self.model.reactions {
            let flux = Expr::Var(self.vars[reaction.id.as_str()].0);
            for (product, list) in [(false, &reaction.reactants), (true, &reaction.products)] {
                for sr in list.iter().filter(|sr| sr.species == species) {
                    let stoichiometry = match &sr.id {
                        Some(id) => Expr::Var(self.vars[id.as_str()].0),
                        None => match sr.stoichiometry {
                            Some(s) => Expr::Num(s),
                            None => {
                                return Err(invalid(
                                    "speciesReference",
                                    &sr.species,
                                    sr.at,
                                    "no stoichiometry (Level 3 has no default)",
                                ));
                            }
                        },
                    };
                    let term = match stoichiometry {
                        Expr::Num(1.0) => flux.clone(),
                        s => Expr::binary(BinOp::Mul, s, flux.clone()),
                    };
                    rate = Some(match (rate, product) {
                        (None, true) => term,
                        (None, false) => Expr::unary(UnOp::Neg, term),
                        (Some(acc), true) => Expr::binary(BinOp::Add, acc, term),
                        (Some(acc), false) => Expr::binary(BinOp::Sub, acc, term),
                    });
                }
            }
        }
        Ok(rate.unwrap_or(Expr::Num(0.0)))
    }

    fn system(mut self) -> Result<OdeSystem> {
        let no_locals = HashMap::new();
        let mut states = Vec::new();
        for &(id, quantity, definition) in &self.states.clone() {
            self.initial_value(id)?;
            let rate = match definition {
                Definition::Rule(rule) => self.resolve(&rule.math, &no_locals)?,
                Definition::Reactions => self.reaction_rate(id)?,
                _ => unreachable!("states are defined by rate rules or reactions"),
            };
            states.push(State {
                id: id.to_string(),
                quantity,
                initial: self.init_memo[id].clone(),
                rate,
            });
        }
        let mut assignments = Vec::new();
        for &(id, quantity, source, definition) in &self.assigned.clone() {
            let expr = match definition {
                Definition::Rule(rule) => self.resolve(&rule.math, &no_locals)?,
                Definition::Initial(id) => {
                    self.initial_value(id)?;
                    self.init_memo[id].clone()
                }
                Definition::Rate(r) => {
                    self.resolve(&self.model.reactions[r].rate, &self.locals(r))?
                }
                Definition::Reactions => unreachable!("assignments are not reaction sums"),
            };
            assignments.push(Assignment {
                id: id.to_string(),
                quantity,
                source,
                expr,
            });
        }
        let mut symbols = std::collections::BTreeMap::new();
        let mut all = self.symbols();
        all.extend(
            self.model
                .reactions
                .iter()
                .enumerate()
                .map(|(i, r)| (r.id.as_str(), Entity::Reaction(i), r.at)),
        );
        for (id, entity, at) in all {
            let kind = match entity {
                Entity::Compartment(_) => Kind::Compartment,
                Entity::Parameter(_) => Kind::Parameter,
                Entity::SpeciesRef(..) => Kind::SpeciesReference,
                Entity::Reaction(_) => Kind::Reaction,
                Entity::Species(i) => {
                    let s = &self.model.species[i];
                    Kind::Species {
                        compartment: self.vars[s.compartment.as_str()].0,
                        only_substance: s.only_substance,
                    }
                }
                Entity::Function => unreachable!("functions hold no value"),
            };
            symbols.insert(
                id.to_string(),
                Symbol {
                    kind,
                    var: self.vars[id].0,
                    at,
                },
            );
        }
        let mut system = OdeSystem {
            model_id: self.model.id.clone(),
            level: self.model.level,
            version: self.model.version,
            states,
            params: std::mem::take(&mut self.params),
            assignments,
            symbols,
        };
        order_assignments(&mut system).map_err(|cycle| {
            let id = cycle.last().expect("a cycle has a member");
            let (tag, at) = self.defining_element(id);
            invalid(
                tag,
                id,
                at,
                format!(
                    "{} depend on each other (a cycle of rules)",
                    cycle.join(" -> ")
                ),
            )
        })?;
        Ok(system)
    }
}
