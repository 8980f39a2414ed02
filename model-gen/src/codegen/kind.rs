//! Which family of admissible functions each field gets: from its differential order
//! (the highest derivative of itself in its pruned field equation: EI v'''' is 4, GJ φ''
//! is 2) and the support the spec states at x = 0. A support that states more or fewer
//! conditions than the order takes is a spec error at the support.

use crate::algebra::expr::{Atom, Point, Sym};
use crate::mechanics::model::{Support, SymKind};
use crate::reduction::derivation::Derivation;
use crate::syntax::diagnostic::Diagnostic;

/// The family of admissible functions: model-core's `model::FieldKind` itself.
pub use model_core::kinds::FieldKind;

/// The highest x-derivative of `field` in its own field equation (4 for bending, 2 for a
/// twist or an axial field), or None if it has no equation or no derivative of itself.
pub fn differential_order(dv: &Derivation, field: Sym) -> Option<u8> {
    let eq = dv.equations.iter().find(
        |e| matches!(e.coord, Atom::Field { sym, dx: 0, at: Point::Var, .. } if sym == field),
    )?;
    let mut top: Option<u8> = None;
    eq.total.any_atom(&mut |a| {
        if let Atom::Field {
            sym,
            dx,
            at: Point::Var,
            ..
        } = a
        {
            if *sym == field && *dx > 0 {
                top = top.max(Some(*dx));
            }
        }
        false
    });
    top
}

/// The family of `field`, or a located error when its support does not fit its order.
pub fn field_kind(dv: &Derivation, field: Sym) -> Result<FieldKind, Diagnostic> {
    let info = dv.model.info(field);
    let SymKind::Field {
        support,
        support_span,
    } = info.kind
    else {
        return Ok(FieldKind::ClampedBeam);
    };
    let name = &info.name;
    let order = differential_order(dv, field);
    let at = support_span.unwrap_or(info.span);
    let fourth = format!("`clamped` ({name} = {name}' = 0) or `pinned` ({name} = {name}'' = 0)");
    match (order, support) {
        (Some(4) | None, Support::Clamped) => Ok(FieldKind::ClampedBeam),
        (Some(4) | None, Support::Pinned) => Ok(FieldKind::PinnedBeam),
        (Some(2) | None, Support::Fixed) => Ok(FieldKind::FixedShaft),
        (Some(2), Support::Clamped | Support::Pinned) => {
            let (word, conds) = if support == Support::Clamped {
                ("clamped", format!("{name} = {name}' = 0"))
            } else {
                ("pinned", format!("{name} = {name}'' = 0"))
            };
            Err(Diagnostic::error(
                at,
                format!("`{name}` is a second-order field (its field equation holds {name}'' at most): it takes one condition at x = 0, and `{word}` states two ({conds})"),
            )
            .label("too many conditions for a second-order field")
            .help(format!("write `fixed` ({name} = 0); {name}' at 0 is left free by the field equation")))
        }
        (Some(4), Support::Fixed) => Err(Diagnostic::error(
            at,
            format!(
                "`{name}` is a fourth-order field (its field equation holds {name}''''): it takes two conditions at x = 0, and `fixed` states one ({name} = 0)"
            ),
        )
        .label("too few conditions for a fourth-order field")
        .help(format!("write {fourth}"))),
        (Some(n), _) if n != 2 && n != 4 => Err(Diagnostic::error(
            info.span,
            format!("`{name}` is a field of differential order {n}: bases exist for second-order (twist, axial) and fourth-order (bending) fields"),
        )
        .label("no admissible-function family for this order")),
        // Free at the root (rigid-body modes): no family here.
        _ => Err(Diagnostic::error(
            at,
            format!("`{name}` has no support at x = 0: the assumed-modes bases need the root fixed"),
        )
        .help(format!("write `fixed` for a second-order field, {fourth} for a fourth-order one"))),
    }
}

/// [`field_kind`] of every field in `fields`.
pub fn field_kinds(dv: &Derivation, fields: &[Sym]) -> Result<Vec<FieldKind>, Diagnostic> {
    fields.iter().map(|f| field_kind(dv, *f)).collect()
}
