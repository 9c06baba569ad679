//! The plan: which effects this scene needs, decided once from the checked model and its
//! kernels' interfaces, each with the reason. The engine runs only what the plan enables, and
//! `polymorph check` prints it.

use crate::ir::expr::{CellAttr, Input};
use crate::ir::model::{
    CellRuleKind, CellValue, Choice, ModelIr, PairRuleKind, Tissue as TissueDef,
};
use crate::jit::kernel::{Kernel, Role, kernel_specs};

/// What one species needs gathered into the cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct Gather {
    pub value: bool,
    pub gradient: bool,
}

/// One line of the plan.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Effect {
    pub name: String,
    pub on: bool,
    pub why: String,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Plan {
    pub mechanics: bool,
    pub grid: bool,
    pub scatter: bool,
    pub velocity: bool,
    /// Per species.
    pub gather: Vec<Gather>,
    pub cell_rules: bool,
    /// The cells' states step with their integrator.
    pub cell_dynamics: bool,
    /// The pair rules need a kernel call per contact (not folded, not a table by type).
    pub pair_kernel: bool,
    pub events: bool,
    pub division: bool,
    pub growth: bool,
    pub effects: Vec<Effect>,
}

fn reads(k: &Kernel, f: impl Fn(&Input) -> bool) -> bool {
    k.inputs.iter().any(f)
}

fn by_role(kernels: &[Kernel], r: Role) -> Option<&Kernel> {
    kernels.iter().find(|k| k.role == r)
}

/// The plan's lines, in the order `polymorph check` prints them.
#[derive(Default)]
struct Effects(Vec<Effect>);

impl Effects {
    fn say(&mut self, name: &str, on: bool, why: String) {
        self.0.push(Effect {
            name: name.to_string(),
            on,
            why,
        })
    }
}

/// What the grid side needs of the cells: scatter, the velocity field, the gather per species.
struct Coupled {
    scatter: bool,
    velocity: bool,
    gather: Vec<Gather>,
}

impl Plan {
    pub fn new(ir: &ModelIr) -> Plan {
        let kernels: Vec<Kernel> = kernel_specs(ir)
            .iter()
            .map(|s| Kernel::new(&ir.arena, s))
            .filter(|k| k.needs_call())
            .collect();
        let mut effects = Effects::default();
        let mechanics = !matches!(ir.tissue, TissueDef::None);
        effects.say(
            "mechanics",
            mechanics,
            if mechanics {
                "the model has a tissue".into()
            } else {
                "`tissue { none }`: no cells".into()
            },
        );
        let grid = !ir.species.is_empty();
        effects.say(
            "grid",
            grid,
            if grid {
                format!("{} species", ir.species.len())
            } else {
                "no species".into()
            },
        );
        let coupled = coupling(ir, &kernels, grid, mechanics, &mut effects);
        let (cell_rules, pair_kernel) = rules(ir, &kernels, mechanics, &mut effects);
        let cell_dynamics = dynamics(ir, mechanics, &mut effects);
        let events = !ir.events.is_empty();
        effects.say("events", events, format!("{} event(s)", ir.events.len()));
        let (division, growth) = mechanics_terms(ir, mechanics, &mut effects);
        Plan {
            mechanics,
            grid,
            scatter: coupled.scatter,
            velocity: coupled.velocity,
            gather: coupled.gather,
            cell_rules,
            cell_dynamics,
            pair_kernel,
            events,
            division,
            growth,
            effects: effects.0,
        }
    }

    /// The plan as `polymorph check` prints it.
    pub fn text(&self) -> String {
        let mut o = String::from("plan\n");
        for e in &self.effects {
            o.push_str(&format!(
                "  {:<18} {:<3} {}\n",
                e.name,
                if e.on { "on" } else { "off" },
                e.why
            ));
        }
        o
    }
}

/// Why the scatter is needed: anything on the grid that depends on which cell covers a node.
fn scatter_reasons(ir: &ModelIr, kernels: &[Kernel]) -> Vec<String> {
    let mut why = Vec::new();
    for s in &ir.species {
        if !s.diffusivity.is_uniform() {
            why.push(format!("{}'s diffusivity differs in cells", s.name));
        }
        if s.advection {
            why.push(format!("{} is advected", s.name));
        }
    }
    for k in [Role::Node, Role::Initial] {
        if let Some(k) = by_role(kernels, k) {
            for input in &k.inputs {
                match input {
                    Input::Inside => why.push("a reaction reads `inside`".into()),
                    Input::Kinetic(i) => why.push(format!(
                        "kinetic {} differs in cells",
                        ir.kinetics[*i as usize].name
                    )),
                    Input::Cell(..) => why.push("a reaction reads `cell.`".into()),
                    _ => {}
                }
            }
        }
    }
    for st in &ir.states {
        for e in &st.exchanges {
            why.push(format!(
                "state {} exchanges with {}",
                st.name, ir.species[e.species as usize].name
            ));
        }
    }
    // Grid outputs that show the cells.
    for name in &ir.output.grid {
        if name == "parent" || name == "inside" {
            why.push(format!("the grid output shows `{name}`"));
        } else if ir
            .kinetics
            .iter()
            .any(|k| k.name == *name && !k.is_uniform())
        {
            why.push(format!("the grid output shows kinetic {name}"));
        }
    }
    why
}

/// Per species: what the cell, pair and remove kernels and the cell outputs read of it.
fn gather_reads(ir: &ModelIr, kernels: &[Kernel]) -> Vec<Gather> {
    let mut gather = vec![Gather::default(); ir.species.len()];
    for role in [
        Role::Cell,
        Role::Pair,
        Role::Remove,
        Role::Rates,
        Role::Jacobian,
    ] {
        if let Some(k) = by_role(kernels, role) {
            for input in &k.inputs {
                if let Input::Cell(_, a) = input {
                    match a {
                        CellAttr::Species(s) => gather[*s as usize].value = true,
                        CellAttr::GradX(s) | CellAttr::GradY(s) => {
                            gather[*s as usize].gradient = true
                        }
                        _ => {}
                    }
                }
            }
        }
    }
    for name in &ir.output.cells {
        if let Some(s) = ir.species.iter().position(|s| &s.name == name) {
            gather[s].value = true;
        }
    }
    gather
}

/// Scatter, velocity field and gather: the coupling between the grid and the tissue.
fn coupling(
    ir: &ModelIr,
    kernels: &[Kernel],
    grid: bool,
    mechanics: bool,
    effects: &mut Effects,
) -> Coupled {
    let mut scatter_why = scatter_reasons(ir, kernels);
    let mut gather = gather_reads(ir, kernels);
    let gathering = gather.iter().any(|g| g.value || g.gradient);
    if gathering {
        scatter_why.push("cells read concentrations (gather)".into());
    }
    scatter_why.dedup();
    let scatter = grid && mechanics && !scatter_why.is_empty();
    effects.say(
        "scatter",
        scatter,
        if !grid || !mechanics {
            "needs both a grid and a tissue".into()
        } else if scatter {
            scatter_why.join("; ")
        } else {
            "nothing on the grid depends on the cells".into()
        },
    );
    let advected: Vec<&str> = ir
        .species
        .iter()
        .filter(|s| s.advection)
        .map(|s| s.name.as_str())
        .collect();
    let velocity = scatter && !advected.is_empty();
    effects.say(
        "velocity field",
        velocity,
        if velocity {
            format!("advected: {}", advected.join(", "))
        } else {
            "no species is advected by the tissue".into()
        },
    );
    for (s, g) in ir.species.iter().zip(&mut gather) {
        if !scatter {
            *g = Gather::default();
        }
        let what = match (g.value, g.gradient) {
            (true, true) => "value and gradient",
            (true, false) => "value",
            (false, true) => "gradient",
            (false, false) => "",
        };
        effects.say(
            &format!("gather {}", s.name),
            g.value || g.gradient,
            if what.is_empty() {
                "no rule or output reads it per cell".into()
            } else {
                format!("{what}, read by rules or outputs")
            },
        );
    }
    Coupled {
        scatter,
        velocity,
        gather,
    }
}

/// Cell rules and pair rules: (a cell kernel call per step, a pair kernel call per contact).
fn rules(ir: &ModelIr, kernels: &[Kernel], mechanics: bool, effects: &mut Effects) -> (bool, bool) {
    let cell_kernel = by_role(kernels, Role::Cell);
    let cell_rules = mechanics && cell_kernel.is_some();
    effects.say(
        "cell rules",
        cell_rules,
        match cell_kernel {
            Some(k) if mechanics => format!("{} computed values per cell", k.computed.len()),
            _ if !ir.cell_rules.is_empty() && mechanics => {
                "every rule is a constant (folded): set once at the start".into()
            }
            _ => "no cell rules".into(),
        },
    );
    let pair = by_role(kernels, Role::Pair);
    let pair_kernel = mechanics
        && pair.is_some_and(|k| {
            reads(k, |i| {
                !matches!(
                    i,
                    Input::Cell(_, CellAttr::Type) | Input::Param(_) | Input::Time
                )
            })
        });
    effects.say(
        "pair rules",
        pair_kernel,
        match pair {
            None if ir.pair_rules.is_empty() => "no contact rules".into(),
            // "off" is the kernel call per contact: say that the rules still apply.
            None => "contact rules applied as constants (folded), no call per contact".into(),
            Some(_) if !pair_kernel => {
                "contact rules applied by cell type from a table, no call per contact".into()
            }
            Some(_) => "called per contact (reads more than the cell types)".into(),
        },
    );
    (cell_rules, pair_kernel)
}

/// The cell states: whether they step, with which method and how often.
fn dynamics(ir: &ModelIr, mechanics: bool, effects: &mut Effects) -> bool {
    let on = mechanics && !ir.states.is_empty();
    let why = if ir.states.is_empty() {
        "no states".to_string()
    } else if !mechanics {
        "no cells to hold the states".to_string()
    } else {
        let names: Vec<&str> = ir.states.iter().map(|s| s.name.as_str()).collect();
        let (dt, h) = (ir.time.dt, ir.numerics.cell_dt);
        let how = if h == dt {
            "every step".to_string()
        } else if h < dt {
            format!("{} steps per mechanics step", (dt / h).round())
        } else {
            format!("once every {} steps", (h / dt).round())
        };
        let exchanges: usize = ir.states.iter().map(|s| s.exchanges.len()).sum();
        format!(
            "{} ({}), {} at cell_dt = {} ({how}){}",
            crate::text::plural(ir.states.len(), "state"),
            names.join(", "),
            ir.numerics.cell_method.word(),
            crate::text::short(h),
            if exchanges > 0 {
                format!(
                    ", {} with the grid",
                    crate::text::plural(exchanges, "exchange")
                )
            } else {
                String::new()
            }
        )
    };
    effects.say("cell dynamics", on, why);
    on
}

/// The mechanics' optional terms; returns (division, growth).
fn mechanics_terms(ir: &ModelIr, mechanics: bool, effects: &mut Effects) -> (bool, bool) {
    let mp = crate::mechanics::MechParams::from_model(&ir.mechanics);
    let rule = |k: CellRuleKind| ir.cell_rule(k).is_some();
    let max_area_finite = match &ir.cell_attrs[1].init {
        CellValue::Sampled(d) => d.upper().0.is_finite(),
        CellValue::Expr(_) => true,
    };
    let division = mechanics && (rule(CellRuleKind::MaxArea) || max_area_finite);
    effects.say(
        "division",
        division,
        if division {
            "cells divide above max_area".into()
        } else {
            "max_area is infinite".into()
        },
    );
    let growth = mechanics
        && (rule(CellRuleKind::GrowthRate)
            || !matches!(
                ir.cell_attrs[0].init,
                CellValue::Sampled(crate::ir::model::Distribution::Constant(v)) if v == 0.0
            ));
    effects.say(
        "growth",
        growth,
        if growth {
            "growth_rate is not zero".into()
        } else {
            "growth_rate is 0".into()
        },
    );
    let bending =
        ir.mechanics.get("bending_stiffness") != 0.0 || rule(CellRuleKind::BendingStiffness);
    effects.say(
        "bending",
        mechanics && bending,
        if bending {
            "bending_stiffness is set"
        } else {
            "bending_stiffness = 0"
        }
        .into(),
    );
    let term = |name: &str, on: bool, coef: &str| {
        (
            name.to_string(),
            on,
            if on {
                format!("{coef} is not zero")
            } else {
                format!("{coef} = 0")
            },
        )
    };
    for (name, on, why) in [
        term("edge gravity", mp.gl != 0.0, "edge_gravity"),
        term("hydrostatics", mp.rho * mp.g != 0.0, "density * gravity"),
        term("drag", mp.rho * mp.cd != 0.0, "density * drag"),
    ] {
        effects.say(&name, mechanics && on, why);
    }
    let friction =
        ir.pair_rule(PairRuleKind::Friction).is_some() || ir.mechanics.get("friction") != 0.0;
    effects.say(
        "friction",
        mechanics && friction,
        if friction {
            "friction is set"
        } else {
            "friction = 0"
        }
        .into(),
    );
    let acceleration = rule(CellRuleKind::Acceleration);
    effects.say(
        "cell acceleration",
        mechanics && acceleration,
        if acceleration {
            "an acceleration rule"
        } else {
            "no acceleration rule"
        }
        .into(),
    );
    (division, growth)
}
