//! Text to syntax tree, with pest. A syntax error becomes one [`Diagnostic`] at the place
//! where the parser got furthest, naming what it expected there in words.

use super::ast::*;
use super::diagnostics::Diagnostic;
use pest::Parser;
use pest::iterators::Pair;

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/polymorph.pest"]
struct PmParser;

/// Deeper nesting than this is refused before parsing, so that no input can exhaust the stack.
const MAX_NESTING: usize = 64;
/// Bound on the parser's work, so that no input can make it run for long.
const CALL_LIMIT: usize = 20_000_000;

pub fn parse(source: &str) -> Result<Model, Diagnostic> {
    check_nesting(source)?;
    pest::set_call_limit(std::num::NonZeroUsize::new(CALL_LIMIT));
    pest::set_error_detail(true);
    let mut pairs = PmParser::parse(Rule::file, source).map_err(|e| syntax_error(e, source, 0))?;
    let file = pairs.next().expect("pest returns the file rule");
    let mut model = Model {
        name: None,
        items: Vec::new(),
    };
    for pair in file.into_inner() {
        match pair.as_rule() {
            Rule::model_decl => model.name = Some(ident(first(pair))),
            Rule::EOI => {}
            _ => model.items.push(item(pair)),
        }
    }
    Ok(model)
}

fn check_nesting(source: &str) -> Result<(), Diagnostic> {
    let mut depth = 0usize;
    for (i, b) in source.bytes().enumerate() {
        match b {
            b'(' | b'{' | b'[' => {
                depth += 1;
                if depth > MAX_NESTING {
                    return Err(Diagnostic::error(
                        "pm::syntax",
                        format!("brackets nested more than {MAX_NESTING} deep"),
                    )
                    .at(Span::new(i, i + 1), "too deep")
                    .help("split the expression with a `param` or simplify it"));
                }
            }
            b')' | b'}' | b']' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    Ok(())
}

fn syntax_error(err: pest::error::Error<Rule>, source: &str, offset: usize) -> Diagnostic {
    use pest::error::{ErrorVariant, InputLocation};
    if std::env::var_os("PM_DEBUG_PARSE").is_some() {
        if let Some(a) = err.parse_attempts() {
            eprintln!("max={} expected={:?} unexpected={:?} stacks={:?}", a.max_position, a.expected_tokens(), a.unexpected_tokens(), a.call_stacks());
        }
        eprintln!("{:?} {:?}", err.location, err.variant);
    }
    let (start, end) = match err.location {
        InputLocation::Pos(p) => (p, p),
        InputLocation::Span((s, e)) => (s, e),
    };
    // Point at the whole token the parser stopped at, or at the end of the file.
    let token_end = source[start..]
        .char_indices()
        .find(|&(i, c)| i > 0 && (c.is_whitespace() || !(c.is_alphanumeric() || c == '_')))
        .map(|(i, _)| start + i)
        .unwrap_or(source.len());
    let end = end
        .max(token_end)
        .max(start + source[start..].chars().next().map_or(0, char::len_utf8));
    let found = if start >= source.len() {
        "the end of the file".to_string()
    } else {
        let tok: String = source[start..end.min(source.len())]
            .chars()
            .take(20)
            .collect();
        format!("`{}`", tok.trim())
    };
    let message = match &err.variant {
        ErrorVariant::ParsingError { positives, .. } => {
            let mut words: Vec<&str> = positives.iter().filter_map(|r| describe(*r)).collect();
            words.sort_unstable();
            words.dedup();
            if words.is_empty() {
                format!("unexpected {found}")
            } else {
                format!("expected {}, found {found}", join_or(&words))
            }
        }
        ErrorVariant::CustomError { message } => message.clone(),
    };
    let label = if start >= source.len() {
        "the file ends here"
    } else {
        "here"
    };
    let span = Span::new(start.min(source.len()), end.min(source.len()));
    let mut d = Diagnostic::error("pm::syntax", message).at(span, label);
    if let Some(h) = syntax_hint(source, start) {
        d = d.help(h);
    }
    d
}

fn syntax_hint(source: &str, pos: usize) -> Option<String> {
    let before = source[..pos.min(source.len())].trim_end();
    let opens = source.matches('{').count();
    let closes = source.matches('}').count();
    if opens > closes && pos >= source.trim_end().len() {
        return Some("a `{` is never closed: add the missing `}`".into());
    }
    if before.ends_with('=') {
        return Some("write a value after `=`, e.g. `dt = 1e-4`".into());
    }
    if source[pos.min(source.len())..].starts_with("=>")
        || source[pos.min(source.len())..].starts_with("= =")
    {
        return Some("comparisons are written `==`".into());
    }
    None
}

fn join_or(words: &[&str]) -> String {
    match words {
        [] => String::new(),
        [a] => a.to_string(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

fn describe(rule: Rule) -> Option<&'static str> {
    Some(match rule {
        Rule::EOI => "the end of the file",
        Rule::model_decl => "`model`",
        Rule::param_decl
        | Rule::time_block
        | Rule::domain_block
        | Rule::tissue_block
        | Rule::types_block
        | Rule::cells_block
        | Rule::kinetic_decl
        | Rule::species_decl
        | Rule::rules_block
        | Rule::contact_block
        | Rule::mechanics_block
        | Rule::numerics_block
        | Rule::event_block
        | Rule::output_block
        | Rule::stray => "a block (`param`, `time`, `domain`, `species`, ...)",
        Rule::expr
        | Rule::expr_no_block
        | Rule::or_expr
        | Rule::and_expr
        | Rule::cmp_expr
        | Rule::add_expr
        | Rule::mul_expr
        | Rule::unary_expr
        | Rule::pow_expr
        | Rule::postfix_expr
        | Rule::paren
        | Rule::call
        | Rule::if_expr
        | Rule::number => "an expression",
        Rule::or_op | Rule::and_op | Rule::cmp_op | Rule::add_op | Rule::mul_op | Rule::pow_op => {
            "an operator"
        }
        Rule::unary_op => "an expression",
        Rule::member => "`.`",
        Rule::ident => "a name",
        Rule::string => "a quoted file name",
        Rule::setting | Rule::range_setting | Rule::list_setting => "a setting (`name = value`)",
        Rule::attr_def | Rule::sampled | Rule::assigned => "`=` or `~`",
        Rule::region_body => "`{`",
        Rule::diffusivity_item | Rule::boundary_item => "a species setting",
        Rule::tissue_load | Rule::tissue_none | Rule::tissue_gen => {
            "a tissue (`load \"file.off\"`, `circle(...)`, `hexagonal(...)` or `none`)"
        }
        Rule::trigger_at | Rule::trigger_when => "`at` or `when`",
        Rule::remove_action | Rule::set_action => {
            "an action (`remove cells where ...` or `set name = ...`)"
        }
        Rule::block => "`{`",
        Rule::args | Rule::arg => "an argument",
        _ => return None,
    })
}

fn span_of(pair: &Pair<Rule>) -> Span {
    let s = pair.as_span();
    Span::new(s.start(), s.end())
}

fn first(pair: Pair<Rule>) -> Pair<Rule> {
    pair.into_inner()
        .next()
        .expect("grammar guarantees a child")
}

fn ident(pair: Pair<Rule>) -> Ident {
    Ident {
        name: pair.as_str().to_string(),
        span: span_of(&pair),
    }
}

/// The span of the leading keyword of an item: its first word.
fn head_span(pair: &Pair<Rule>) -> Span {
    let s = span_of(pair);
    let text = pair.as_str();
    let n = text
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(text.len());
    Span::new(s.start, s.start + n)
}

fn item(pair: Pair<Rule>) -> Item {
    let span = span_of(&pair);
    let head = head_span(&pair);
    let rule = pair.as_rule();
    let mut inner = pair.into_inner();
    let kind = match rule {
        Rule::param_decl => {
            let name = ident(inner.next().unwrap());
            ItemKind::Param {
                name,
                value: expr(inner.next().unwrap()),
            }
        }
        Rule::time_block => ItemKind::Time(inner.map(setting).collect()),
        Rule::domain_block => {
            let mut ranges = Vec::new();
            let mut settings = Vec::new();
            for p in inner {
                match p.as_rule() {
                    Rule::range_setting => {
                        let span = span_of(&p);
                        let mut i = p.into_inner();
                        ranges.push(RangeSetting {
                            key: ident(i.next().unwrap()),
                            lo: expr(i.next().unwrap()),
                            hi: expr(i.next().unwrap()),
                            span,
                        });
                    }
                    _ => settings.push(setting(p)),
                }
            }
            ItemKind::Domain { ranges, settings }
        }
        Rule::tissue_block => ItemKind::Tissue(inner.next().map(|p| {
            let span = span_of(&p);
            match p.as_rule() {
                Rule::tissue_load => {
                    let s = first(p);
                    let text = s.as_str();
                    TissueSource::Load {
                        path: text[1..text.len() - 1].to_string(),
                        span: span_of(&s),
                    }
                }
                Rule::tissue_none => TissueSource::None(span),
                _ => {
                    let mut i = p.into_inner();
                    let name = ident(i.next().unwrap());
                    let args = i.next().map(args).unwrap_or_default();
                    TissueSource::Generator(Call { name, args, span })
                }
            }
        })),
        Rule::types_block => ItemKind::CellTypes(inner.map(ident).collect()),
        Rule::cells_block => ItemKind::Cells(inner.map(attr_def).collect()),
        Rule::kinetic_decl => {
            let name = ident(inner.next().unwrap());
            ItemKind::Kinetic {
                name,
                value: region_value(inner.next().unwrap()),
            }
        }
        Rule::species_decl => {
            let name = ident(inner.next().unwrap());
            let items = inner
                .map(|p| {
                    let span = span_of(&p);
                    match p.as_rule() {
                        Rule::diffusivity_item => {
                            SpeciesItem::Diffusivity(region_value(first(p)), span)
                        }
                        Rule::boundary_item => {
                            let mut i = p.into_inner();
                            SpeciesItem::Boundary {
                                side: ident(i.next().unwrap()),
                                condition: call(i.next().unwrap()),
                                span,
                            }
                        }
                        _ => SpeciesItem::Setting(setting(p)),
                    }
                })
                .collect();
            ItemKind::Species { name, items }
        }
        Rule::rules_block => ItemKind::Rules(inner.map(setting).collect()),
        Rule::contact_block => ItemKind::Contact(inner.map(setting).collect()),
        Rule::mechanics_block => ItemKind::Mechanics(inner.map(setting).collect()),
        Rule::numerics_block => ItemKind::Numerics(inner.map(setting).collect()),
        Rule::event_block => {
            let name = ident(inner.next().unwrap());
            let t = inner.next().unwrap();
            let trigger = match t.as_rule() {
                Rule::trigger_at => Trigger::At(expr(first(t))),
                _ => Trigger::When(expr(first(t))),
            };
            let actions = inner
                .map(|p| {
                    let span = span_of(&p);
                    match p.as_rule() {
                        Rule::remove_action => Action::Remove {
                            condition: p.into_inner().next().map(expr),
                            span,
                        },
                        _ => {
                            let mut i = p.into_inner();
                            Action::Set {
                                param: ident(i.next().unwrap()),
                                value: expr(i.next().unwrap()),
                                span,
                            }
                        }
                    }
                })
                .collect();
            ItemKind::Event {
                name,
                trigger,
                actions,
            }
        }
        Rule::output_block => {
            let mut settings = Vec::new();
            let mut lists = Vec::new();
            for p in inner {
                if p.as_rule() == Rule::list_setting {
                    let span = span_of(&p);
                    let mut i = p.into_inner();
                    let key = ident(i.next().unwrap());
                    lists.push(ListSetting {
                        key,
                        items: i.map(ident).collect(),
                        span,
                    });
                } else {
                    settings.push(setting(p));
                }
            }
            ItemKind::Output { settings, lists }
        }
        Rule::stray => ItemKind::Unknown(ident(inner.next().unwrap())),
        r => unreachable!("unexpected top-level rule {r:?}"),
    };
    Item { kind, head, span }
}

fn setting(pair: Pair<Rule>) -> Setting {
    let span = span_of(&pair);
    let mut i = pair.into_inner();
    Setting {
        key: ident(i.next().unwrap()),
        value: expr(i.next().unwrap()),
        span,
    }
}

fn attr_def(pair: Pair<Rule>) -> AttrDef {
    let span = span_of(&pair);
    let mut i = pair.into_inner();
    let name = ident(i.next().unwrap());
    let v = i.next().unwrap();
    let value = match v.as_rule() {
        Rule::sampled => AttrValue::Sampled(call(first(v))),
        _ => AttrValue::Assigned(expr(first(v))),
    };
    AttrDef { name, value, span }
}

fn region_value(pair: Pair<Rule>) -> RegionValue {
    let span = span_of(&pair);
    match pair.as_rule() {
        Rule::assigned => RegionValue::Uniform(expr(first(pair))),
        _ => RegionValue::Regions(pair.into_inner().map(attr_def).collect(), span),
    }
}

fn call(pair: Pair<Rule>) -> Call {
    let span = span_of(&pair);
    let mut i = pair.into_inner();
    let name = ident(i.next().unwrap());
    Call {
        name,
        args: i.next().map(args).unwrap_or_default(),
        span,
    }
}

fn args(pair: Pair<Rule>) -> Vec<Arg> {
    pair.into_inner()
        .map(|a| {
            let span = span_of(&a);
            let mut parts: Vec<Pair<Rule>> = a.into_inner().collect();
            let value = expr(parts.pop().unwrap());
            let name = parts.pop().map(ident);
            Arg { name, value, span }
        })
        .collect()
}

fn expr(pair: Pair<Rule>) -> Expr {
    let span = span_of(&pair);
    match pair.as_rule() {
        Rule::expr | Rule::expr_no_block | Rule::primary | Rule::block => expr(first(pair)),
        Rule::paren => {
            let mut e = expr(first(pair));
            e.span = span;
            e
        }
        Rule::if_expr => {
            let mut i = pair.into_inner();
            let cond = expr(i.next().unwrap());
            let then = expr(i.next().unwrap());
            let other = expr(i.next().unwrap());
            Expr {
                kind: ExprKind::If(Box::new(cond), Box::new(then), Box::new(other)),
                span,
            }
        }
        Rule::or_expr | Rule::and_expr | Rule::cmp_expr | Rule::add_expr | Rule::mul_expr => {
            let mut i = pair.into_inner();
            let mut lhs = expr(i.next().unwrap());
            while let Some(op) = i.next() {
                let rhs = expr(i.next().unwrap());
                let op = binop(op.as_str());
                let span = lhs.span.to(rhs.span);
                lhs = Expr {
                    kind: ExprKind::Binary(op, Box::new(lhs), Box::new(rhs)),
                    span,
                };
            }
            lhs
        }
        Rule::pow_expr => {
            let mut i = pair.into_inner();
            let base = expr(i.next().unwrap());
            match (i.next(), i.next()) {
                (Some(_), Some(rhs)) => Expr {
                    kind: ExprKind::Binary(BinOp::Pow, Box::new(base), Box::new(expr(rhs))),
                    span,
                },
                _ => base,
            }
        }
        Rule::unary_expr => {
            let parts: Vec<Pair<Rule>> = pair.into_inner().collect();
            let (ops, operand) = parts.split_at(parts.len() - 1);
            let mut e = expr(operand[0].clone());
            for op in ops.iter().rev() {
                let op_span = span_of(op);
                let op = if op.as_str() == "-" {
                    UnOp::Neg
                } else {
                    UnOp::Not
                };
                e = Expr {
                    span: op_span.to(e.span),
                    kind: ExprKind::Unary(op, Box::new(e)),
                };
            }
            e
        }
        Rule::postfix_expr => {
            let mut i = pair.into_inner();
            let mut e = expr(i.next().unwrap());
            for m in i {
                let field = ident(first(m));
                let span = e.span.to(field.span);
                e = Expr {
                    kind: ExprKind::Member(Box::new(e), field),
                    span,
                };
            }
            e
        }
        Rule::call => Expr {
            kind: ExprKind::Call(call(pair)),
            span,
        },
        Rule::ident => Expr {
            kind: ExprKind::Name(ident(pair)),
            span,
        },
        Rule::number => Expr {
            // The grammar only admits decimal literals, which Rust parses (overflow gives inf,
            // which the checker reports).
            kind: ExprKind::Number(pair.as_str().parse().unwrap_or(f64::INFINITY)),
            span,
        },
        r => unreachable!("unexpected expression rule {r:?}"),
    }
}

fn binop(s: &str) -> BinOp {
    match s {
        "||" => BinOp::Or,
        "&&" => BinOp::And,
        "==" => BinOp::Eq,
        "!=" => BinOp::Ne,
        "<" => BinOp::Lt,
        "<=" => BinOp::Le,
        ">" => BinOp::Gt,
        ">=" => BinOp::Ge,
        "+" => BinOp::Add,
        "-" => BinOp::Sub,
        "*" => BinOp::Mul,
        "/" => BinOp::Div,
        _ => BinOp::Pow,
    }
}
