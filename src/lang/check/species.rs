//! `species` blocks (diffusivity, boundaries, initial value, reaction) and the `numerics`
//! block, which says how the grid solver steps them.

use super::state::{Checker, Scope, err, suggest};
use crate::ir::model::*;
use crate::lang::ast::{self, Ident, ItemKind, Setting, Span};
use crate::text::short;

impl Checker<'_> {
    /// The species, in order.
    pub(super) fn species_blocks(&mut self, m: &ast::Model) -> Vec<Species> {
        let mut species = Vec::new();
        let mut declared = std::collections::HashSet::new();
        for item in &m.items {
            if let ItemKind::Species { name, items } = &item.kind
                && self.species_names.contains(&name.name)
                && declared.insert(name.name.clone())
                && let Some(s) = self.species(name, items, item.span)
            {
                species.push(s);
            }
        }
        species
    }

    pub(super) fn species(
        &mut self,
        name: &Ident,
        items: &[ast::SpeciesItem],
        span: Span,
    ) -> Option<Species> {
        let mut diffusivity = None;
        let mut boundaries = [
            Boundary::ZeroFlux,
            Boundary::ZeroFlux,
            Boundary::ZeroFlux,
            Boundary::ZeroFlux,
        ];
        let mut boundary_seen: [Option<Span>; 4] = [None; 4];
        let mut settings = Vec::new();
        for item in items {
            match item {
                ast::SpeciesItem::Diffusivity(v, span) => {
                    if diffusivity.is_some() {
                        self.report(
                            err(
                                "pm::duplicate-setting",
                                format!("the diffusivity of `{}` is given twice", name.name),
                            )
                            .at(*span, "given again here"),
                        );
                        continue;
                    }
                    diffusivity = Some(self.region_value(v, true, name));
                }
                ast::SpeciesItem::Boundary {
                    side,
                    condition,
                    span,
                } => {
                    let sides: Vec<usize> = match side.name.as_str() {
                        "west" => vec![0],
                        "east" => vec![1],
                        "south" => vec![2],
                        "north" => vec![3],
                        "all" => vec![0, 1, 2, 3],
                        other => {
                            let d = err(
                                "pm::unknown-name",
                                format!("`{other}` is not a side of the domain"),
                            )
                            .at(side.span, "unknown side")
                            .help_opt(suggest(
                                other,
                                &["west", "east", "south", "north", "all"],
                                "the sides are",
                            ));
                            self.report(d);
                            continue;
                        }
                    };
                    let Some(b) = self.boundary(condition) else {
                        continue;
                    };
                    for s in sides {
                        if let Some(first) = boundary_seen[s] {
                            self.report(
                                err(
                                    "pm::duplicate-setting",
                                    format!(
                                        "the {} boundary of `{}` is given twice",
                                        Side::ALL[s].name(),
                                        name.name
                                    ),
                                )
                                .at(*span, "given again here")
                                .also(first, "first given here"),
                            );
                            continue;
                        }
                        boundary_seen[s] = Some(*span);
                        boundaries[s] = b.clone();
                    }
                }
                ast::SpeciesItem::Setting(s) => settings.push(s.clone()),
            }
        }
        let s = self.settings_also(
            &settings,
            &["anisotropy", "initial", "advection", "reaction"],
            &["diffusivity", "boundary"],
            "species",
        );
        let anisotropy = match s.get("anisotropy") {
            Some(set) => {
                let v = self.const_expr(&set.value, "the anisotropy")?;
                if v < 0.0 {
                    self.report(
                        err(
                            "pm::out-of-range",
                            format!("the anisotropy must not be negative, but it is {v}"),
                        )
                        .at(set.value.span, "negative")
                        .help("anisotropy scales the diffusivity along y: 1 is isotropic"),
                    );
                    return None;
                }
                v
            }
            None => 1.0,
        };
        let initial = match s.get("initial") {
            Some(set) => self.scalar(&set.value, Scope::Initial),
            None => self.arena.constant(0.0),
        };
        let advection = self.enum_setting(
            s.get("advection"),
            &[
                ("on", true),
                ("off", false),
                ("true", true),
                ("false", false),
            ],
            false,
        );
        let (reaction, reaction_span) = match s.get("reaction") {
            Some(set) => (self.scalar(&set.value, Scope::Node), Some(set.value.span)),
            None => (self.arena.constant(0.0), None),
        };
        let (inside, outside) =
            diffusivity.unwrap_or((CellValue::Sampled(Distribution::Constant(0.0)), 0.0));
        Some(Species {
            name: name.name.clone(),
            diffusivity: Coefficient {
                name: format!("diffusivity_{}", name.name),
                inside,
                outside,
                span,
            },
            anisotropy,
            boundaries,
            initial,
            advection,
            reaction,
            reaction_span,
            span,
        })
    }

    pub(super) fn boundary(&mut self, call: &ast::Call) -> Option<Boundary> {
        let kinds = ["dirichlet", "neumann", "zero_flux"];
        match call.name.name.as_str() {
            "dirichlet" | "neumann" => {
                let slots = self.call_args(call, &["value"])?;
                let Some(arg) = slots[0] else {
                    self.report(
                        err(
                            "pm::missing-argument",
                            format!("`{}` needs a value", call.name.name),
                        )
                        .at(call.span, "no value")
                        .help(format!("e.g. `{}(1)`", call.name.name)),
                    );
                    return None;
                };
                let h = self.scalar(&arg.value, Scope::Boundary);
                Some(if call.name.name == "dirichlet" {
                    Boundary::Dirichlet(h)
                } else {
                    Boundary::Neumann(h)
                })
            }
            "zero_flux" => {
                if !call.args.is_empty() {
                    self.report(
                        err("pm::too-many-arguments", "`zero_flux()` takes no arguments")
                            .at(call.span, "here"),
                    );
                }
                Some(Boundary::ZeroFlux)
            }
            other => {
                let d = err(
                    "pm::unknown-name",
                    format!("unknown boundary condition `{other}`"),
                )
                .at(call.name.span, "not a boundary condition")
                .help_opt(suggest(other, &kinds, "the boundary conditions are"));
                self.report(d);
                None
            }
        }
    }

    pub(super) fn numerics(
        &mut self,
        item: Option<&ast::Item>,
        time: Option<&Time>,
    ) -> Option<Numerics> {
        let empty = Vec::new();
        let settings = match item {
            Some(ast::Item {
                kind: ItemKind::Numerics(s),
                ..
            }) => s,
            _ => &empty,
        };
        let s = self.settings(
            settings,
            &[
                "diffusion",
                "diffusion_form",
                "advection",
                "reaction",
                "chemistry_dt",
                "substep",
                "velocity_outside",
                "idw_radius",
                "cell_method",
                "cell_dt",
            ],
            "numerics",
        );
        let diffusion = self.enum_setting(
            s.get("diffusion"),
            DiffusionScheme::CHOICES,
            DiffusionScheme::Explicit,
        );
        let diffusion_form = self.enum_setting(
            s.get("diffusion_form"),
            DiffusionForm::CHOICES,
            DiffusionForm::Conservative,
        );
        let advection = self.enum_setting(
            s.get("advection"),
            AdvectionScheme::CHOICES,
            AdvectionScheme::VanLeer,
        );
        let reaction = self.enum_setting(
            s.get("reaction"),
            ReactionScheme::CHOICES,
            ReactionScheme::Explicit,
        );
        let substep = self.enum_setting(
            s.get("substep"),
            &[
                ("on", true),
                ("off", false),
                ("true", true),
                ("false", false),
            ],
            false,
        );
        let velocity_outside = self.enum_setting(
            s.get("velocity_outside"),
            VelocityOutside::CHOICES,
            VelocityOutside::Idw,
        );
        let idw_radius = match s.get("idw_radius") {
            Some(_) => {
                let v = self.const_setting(s.get("idw_radius"));
                Some(self.positive(
                    v,
                    "`idw_radius`",
                    "a cutoff radius in length units, e.g. `idw_radius = 7`",
                )?)
            }
            None => None,
        };
        let t = time?;
        let dt = t.dt;
        let chemistry_dt = match s.get("chemistry_dt") {
            Some(set) => self.step_interval(set, t, &CHEMISTRY_DT)?,
            None => dt,
        };
        let cell_method =
            self.enum_setting(s.get("cell_method"), CellMethod::CHOICES, CellMethod::Euler);
        let cell_dt = match s.get("cell_dt") {
            Some(set) => self.step_interval(set, t, &CELL_DT)?,
            None => dt,
        };
        Some(Numerics {
            diffusion,
            diffusion_form,
            advection,
            reaction,
            chemistry_dt,
            substep,
            velocity_outside,
            idw_radius,
            cell_method,
            cell_dt,
        })
    }

    /// `chemistry_dt` or `cell_dt`: a whole multiple or fraction of the mechanics' dt,
    /// within the sub-steps a step may take, and dividing the steps between frames.
    fn step_interval(&mut self, set: &Setting, t: &Time, w: &Interval) -> Option<f64> {
        let (key, subject, steps) = (w.key, w.subject, w.steps);
        let dt = t.dt;
        let v = self.const_setting(Some(&set));
        let c = self.positive(v, &format!("`{key}`"), w.example)?;
        let ratio = if c >= dt { c / dt } else { dt / c };
        if (ratio - ratio.round()).abs() > 1e-9 * ratio {
            self.report(
                err(
                    "pm::out-of-range",
                    format!("{key} = {c} is neither a whole multiple nor a whole fraction of dt = {dt}"),
                )
                .at(set.value.span, "here")
                .help(format!(
                    "{subject} steps N times per mechanics step or once every N steps: e.g. `{key} = {}` or `{}`",
                    dt * ratio.round().max(1.0),
                    dt / ratio.round().max(1.0)
                )),
            );
            return None;
        }
        let n = ratio.round();
        let max = crate::chemistry::stability::MAX_SUBSTEPS as f64;
        if c < dt && n > max {
            self.report(
                err(
                    "pm::out-of-range",
                    format!(
                        "{key} = {} would take {} {steps} per mechanics step, more than the {max} allowed",
                        short(c),
                        short(n)
                    ),
                )
                .at(set.value.span, "here")
                .help(format!(
                    "make the mechanics' dt smaller instead, or use a {key} of at least {}",
                    short(dt / max)
                )),
            );
            return None;
        }
        // Frames must show the chemistry (or the cells) at their own time, not at its last
        // step before: the interval must divide the frames'.
        if c > dt && (n > t.every as f64 || t.every % n as u64 != 0) {
            self.report(
                err(
                    "pm::conflict",
                    format!(
                        "{key} = {} (once every {} steps) does not divide the time between frames, {} steps of dt = {}: frames would show {} of an earlier time",
                        short(c),
                        short(n),
                        t.every,
                        short(dt),
                        w.shown
                    ),
                )
                .at(set.value.span, "here")
                .help(format!(
                    "use a {key} whose number of steps divides {}, e.g. `{key} = {}`",
                    t.every,
                    short(dt * crate::ir::model::largest_divisor_at_most(t.every, n as u64) as f64)
                )),
            );
            return None;
        }
        Some(c)
    }
}

/// The words of a step interval's messages.
struct Interval {
    key: &'static str,
    /// What steps: "the chemistry".
    subject: &'static str,
    /// Its steps, counted: "chemistry steps".
    steps: &'static str,
    /// What a frame would show late: "the chemistry".
    shown: &'static str,
    example: &'static str,
}

const CHEMISTRY_DT: Interval = Interval {
    key: "chemistry_dt",
    subject: "the chemistry",
    steps: "chemistry steps",
    shown: "the chemistry",
    example: "e.g. `chemistry_dt = 1e-3`",
};

const CELL_DT: Interval = Interval {
    key: "cell_dt",
    subject: "the cell states",
    steps: "cell steps",
    shown: "the cell states",
    example: "e.g. `cell_dt = 1e-3`",
};
