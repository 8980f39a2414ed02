//! `mass_blocks`: the coordinates M couples, as a label per coordinate (the components of
//! the mass terms' row–column graph), so that the runtime factors each diagonal block of
//! M on its own. Read off the terms, so it holds at every state and effect mask.

use super::Emitter;
use crate::codegen::discretize::Row;
use crate::codegen::layout::Column;

impl Emitter<'_> {
    /// Per coordinate, the smallest coordinate of its block.
    fn block_labels(&self) -> Vec<usize> {
        let lay = self.lay;
        let mut parent: Vec<usize> = (0..lay.dim).collect();
        fn root(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                parent[i] = parent[parent[i]];
                i = parent[i];
            }
            i
        }
        let field_range = |fi: usize| {
            let (_, off, n) = lay.fields[fi];
            off..off + n
        };
        fn join(parent: &mut [usize], a: usize, b: usize) {
            let (ra, rb) = (root(parent, a), root(parent, b));
            parent[ra.max(rb)] = ra.min(rb);
        }
        for t in &lay.terms {
            let Some(col) = t.accel else { continue };
            let rows = match t.row {
                Row::Coord(_) => {
                    let o = lay.row_offset(t.row);
                    o..o + 1
                }
                Row::Field(f) => match lay.field_index(f) {
                    Some(fi) => field_range(fi),
                    None => 0..lay.dim,
                },
            };
            let cols = match col {
                Column::Coord(o) => o..o + 1,
                Column::Mode { field, .. } => field_range(field),
            };
            for i in rows.chain(cols.clone()) {
                join(&mut parent, i, cols.start);
            }
        }
        (0..lay.dim).map(|i| root(&mut parent, i)).collect()
    }

    /// The `mass_blocks` override of the `Model` impl.
    pub(super) fn mass_blocks_fn(&self) -> String {
        let labels: Vec<String> = self.block_labels().iter().map(usize::to_string).collect();
        format!(
            r#"
    fn mass_blocks(&self) -> &[usize] {{
        &[{}]
    }}
"#,
            labels.join(", ")
        )
    }
}
