//! The tissue as a ParaView file: the polygons with their area, perimeter, type and
//! neighbour count, any per-cell values the caller adds, and the vertex velocities.

use super::vtk::{CellField, CellMesh, FieldData, PointField, write_vtp_with_points};
use crate::mechanics::Tissue;
use std::path::Path;

/// Writes `t` to `path` (`.vtp`); `neighbours` is one count per cell, `extra` more per-cell
/// fields (one value per cell each).
pub fn write_tissue_vtp(
    path: &Path,
    t: &Tissue,
    neighbours: &[u32],
    extra: &[CellField],
) -> std::io::Result<()> {
    let n = t.cell_count();
    let area: Vec<f64> = (0..n).map(|p| t.area(p)).collect();
    let perimeter: Vec<f64> = (0..n).map(|p| t.perimeter(p)).collect();
    let kind: Vec<i32> = t.cell_type.iter().map(|&k| k as i32).collect();
    let neigh: Vec<i32> = neighbours.iter().map(|&k| k as i32).collect();
    let mut fields = vec![
        CellField {
            name: "area",
            data: FieldData::F64(&area),
        },
        CellField {
            name: "perimeter",
            data: FieldData::F64(&perimeter),
        },
        CellField {
            name: "type",
            data: FieldData::I32(&kind),
        },
        CellField {
            name: "neighbours",
            data: FieldData::I32(&neigh),
        },
    ];
    fields.extend_from_slice(extra);
    let velocity: Vec<f64> = t.vx.iter().zip(&t.vy).flat_map(|(a, b)| [*a, *b]).collect();
    let points = [PointField {
        name: "velocity",
        data: FieldData::Vec2(&velocity),
    }];
    let mesh = CellMesh {
        x: &t.x,
        y: &t.y,
        offsets: &t.offsets,
    };
    write_vtp_with_points(path, &mesh, &fields, &points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_named_binary_fields() {
        let dir = std::env::temp_dir().join(format!("pm-cells-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("cells.vtp");
        let mut t = Tissue::hexagonal(2, 2, 1.0, 0.0, 0.0, 0.01, 0.2);
        t.cell_type = vec![0, 1, 2, 1];
        let c1 = [0.5, 0.25, 0.125, 1.0];
        write_tissue_vtp(
            &path,
            &t,
            &[2, 2, 3, 1],
            &[CellField {
                name: "c1",
                data: FieldData::F64(&c1),
            }],
        )
        .unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        for name in ["area", "perimeter", "type", "neighbours", "c1", "velocity"] {
            assert!(
                text.contains(&format!("Name=\"{name}\"")),
                "{name} in the file"
            );
        }
        assert!(text.contains(&format!("NumberOfPolys=\"{}\"", t.cell_count())));
        assert!(text.contains(&format!("NumberOfPoints=\"{}\"", t.vertex_count())));
        assert!(!text.contains("format=\"ascii\""));
        // A field of the wrong length is refused, not written.
        let bad = [1.0];
        assert!(
            write_tissue_vtp(
                &path,
                &t,
                &[0; 4],
                &[CellField {
                    name: "bad",
                    data: FieldData::F64(&bad)
                }]
            )
            .is_err()
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
