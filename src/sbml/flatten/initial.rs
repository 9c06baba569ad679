//! Values at `t = 0`: attributes, overridden by initial assignments, with assignment rules
//! holding as at any time, each substituted into the next so that every value is an
//! expression of the params.

use super::{Entity, Flattener, convert, invalid, rule_tag};
use crate::sbml::document::{Reaction, RuleKind};
use crate::sbml::error::{Location, Result};
use crate::sbml::expr::{Expr, Name, Var};
use std::collections::HashMap;

impl<'m> Flattener<'m> {
    /// An expression at `t = 0`, in terms of the params.
    pub(super) fn resolve_initial(
        &mut self,
        math: &Expr<Name>,
        locals: &HashMap<&'m str, f64>,
    ) -> Result<Expr> {
        // Names are checked (each error at its own place) and collected first, since their
        // values need `&mut self`.
        self.resolve(math, locals)?;
        let mut ids: Vec<&'m str> = Vec::new();
        math.for_each_var(&mut |name| {
            if let Some((id, &entity)) = self.names.get_key_value(name.id.as_str())
                && !locals.contains_key(name.id.as_str())
            {
                ids.push(id);
                if let Entity::Species(i) = entity {
                    ids.push(self.model.species[i].compartment.as_str());
                }
            }
        });
        for id in ids {
            self.initial_value(id)?;
        }
        let mut held = |f: &Self, id: &'m str| Ok(f.init_memo[id].clone());
        let e = math.try_map(&mut |name| self.read(name, locals, &mut held))?;
        Ok(e.into_f64().at_time(0.0))
    }

    /// The value at `t = 0` of a symbol, as the quantity its variable holds.
    pub(super) fn initial_value(&mut self, id: &'m str) -> Result<()> {
        if self.init_memo.contains_key(id) {
            return Ok(());
        }
        if let Some(start) = self.visiting.iter().position(|v| *v == id) {
            let cycle = self.visiting[start..].join(" -> ");
            let (tag, at) = self.defining_element(id);
            return Err(invalid(
                tag,
                id,
                at,
                format!("the initial values of {cycle} -> {id} depend on each other"),
            ));
        }
        self.visiting.push(id);
        let value = self.compute_initial(id);
        self.visiting.pop();
        self.init_memo.insert(id, value?);
        Ok(())
    }

    /// The element that defines a symbol's initial value (for a cycle's message).
    pub(super) fn defining_element(&self, id: &str) -> (&'static str, Location) {
        if let Some(rule) = self.rules.get(id) {
            return (rule_tag(rule), rule.at);
        }
        if let Some(ia) = self.initial.get(id) {
            return ("initialAssignment", ia.at);
        }
        match self.names[id] {
            Entity::Reaction(r) => ("reaction", self.model.reactions[r].at),
            _ => ("symbol", Location::default()),
        }
    }

    pub(super) fn compute_initial(&mut self, id: &'m str) -> Result<Expr> {
        let entity = self.names[id];
        let no_locals = HashMap::new();
        if let Entity::Reaction(r) = entity {
            let reaction: &'m Reaction = &self.model.reactions[r];
            return self.resolve_initial(&reaction.rate, &self.locals(r));
        }
        let (var, held) = self.vars[id];
        if let Var::Param(_) = var {
            return Ok(Expr::Var(var));
        }
        let size = |f: &mut Self| -> Result<Expr> {
            let Entity::Species(i) = entity else {
                unreachable!("only species convert");
            };
            let compartment = f.model.species[i].compartment.as_str();
            f.initial_value(compartment)?;
            Ok(f.init_memo[compartment].clone())
        };
        let math_quantity = self.math_quantity(entity);
        // A species held as amount though given as concentration converts below.
        let defined = match self.rules.get(id) {
            Some(rule) if rule.kind == RuleKind::Assignment => Some(&rule.math),
            _ => self.initial.get(id).map(|ia| &ia.math),
        };
        if let Some(math) = defined {
            let v = self.resolve_initial(math, &no_locals)?;
            return match (math_quantity, held) {
                (a, b) if a == b => Ok(v),
                _ => {
                    let s = size(self)?;
                    convert(v, math_quantity, held, || Ok(s))
                }
            };
        }
        let Some((value, given, _)) = self.attribute(entity) else {
            let (tag, at) = match entity {
                Entity::SpeciesRef(r, p, k) => ("speciesReference", self.species_ref(r, p, k).at),
                Entity::Species(i) => ("species", self.model.species[i].at),
                _ => ("parameter", Location::default()),
            };
            return Err(invalid(
                tag,
                id,
                at,
                "no initial value: neither an attribute nor an initial assignment gives one",
            ));
        };
        if given == held {
            return Ok(Expr::Num(value));
        }
        let s = size(self)?;
        convert(Expr::Num(value), given, held, || Ok(s))
    }
}
