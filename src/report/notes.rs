//! Notes the run prints at its end that read the model: what a removal for a small area
//! means in it.

use crate::ir::model::*;

/// Whether some cell of the model may shrink: a `growth_rate` rule (it may be negative), or
/// a growth attribute that can be drawn (or is computed) below zero.
pub fn has_shrinking_cells(ir: &ModelIr) -> bool {
    if ir.cell_rule(CellRuleKind::GrowthRate).is_some() {
        return true;
    }
    match ir.cell_attrs.first().map(|a| &a.init) {
        Some(CellValue::Sampled(d)) => d.lower() < 0.0,
        Some(CellValue::Expr(_)) => true,
        None => false,
    }
}

/// The note for `removals` cells removed for an area below `min_area`, without an event that
/// removes cells: a blow-up, unless the model has cells that shrink.
pub fn removal_note(ir: &ModelIr, removals: u64, min_area: f64) -> String {
    let head = format!("{removals} cell(s) were removed for an area below min_area = {min_area}");
    if has_shrinking_cells(ir) {
        format!(
            "{head}; the model has cells that may shrink (a growth rate below zero), which \
             would explain it; if none was meant to vanish, cells collapsed or turned inside \
             out (a mechanical blow-up: try a smaller dt)"
        )
    } else {
        format!(
            "{head}; with no shrinking cells in the model that means cells collapsed or \
             turned inside out (a mechanical blow-up: try a smaller dt)"
        )
    }
}
