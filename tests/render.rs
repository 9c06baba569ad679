//! `polymorph::io::render`: pictures of synthetic run folders written with the project's own
//! writers, checked pixel by pixel.

use polymorph::io::cells::write_tissue_vtp;
use polymorph::io::render::{
    CellStyle, ColourMap, FieldKind, RenderError, RenderOptions, frame_layout, render_folder,
    type_colour,
};
use polymorph::io::vtk::{CellField, FieldData, GridField, GridMesh, write_pvd, write_vts};
use polymorph::io::vtk_read::{read_vtp, read_vts};
use polymorph::mechanics::Tissue;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        static N: AtomicU64 = AtomicU64::new(0);
        let p = std::env::temp_dir().join(format!(
            "polymorph-render-{tag}-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if std::env::var_os("POLYMORPH_KEEP_RENDER").is_none() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// The hot spot of the synthetic field, in the domain's upper right.
const HOT: (f64, f64) = (3.5, 3.0);
/// Its peak in frame k is `k + 1`.
const FRAMES: usize = 3;

fn grid_mesh() -> GridMesh {
    GridMesh {
        nx: 101,
        ny: 81,
        x0: -5.0,
        y0: -4.0,
        dx: 0.1,
        dy: 0.1,
    }
}

fn tissue() -> Tissue {
    let mut t = Tissue::hexagonal(3, 4, 1.0, -0.5, -0.5, 0.05, 0.3);
    t.cell_type = (0..t.cell_count() as u32).map(|p| p % 3).collect();
    t
}

/// A run folder: `FRAMES` frames at t = 0, 0.5, 1 (cells and/or grid), the grid field `c`
/// a Gaussian around `HOT` of peak k + 1, and `parent`; the cells carry `c1` = cell index.
fn run_folder(dir: &Path, with_cells: bool, with_grid: bool) {
    run_folder_of(dir, &tissue(), with_cells, with_grid);
}

/// `run_folder` with the given tissue.
fn run_folder_of(dir: &Path, t: &Tissue, with_cells: bool, with_grid: bool) {
    let g = grid_mesh();
    let n = t.cell_count();
    let mut cells = Vec::new();
    let mut grids = Vec::new();
    for k in 0..FRAMES {
        let time = k as f64 * 0.5;
        if with_cells {
            let name = format!("cells_{k:06}.vtp");
            let c1: Vec<f64> = (0..n).map(|p| p as f64).collect();
            write_tissue_vtp(
                &dir.join(&name),
                t,
                &vec![3; n],
                &[CellField {
                    name: "c1",
                    data: FieldData::F64(&c1),
                }],
            )
            .unwrap();
            cells.push((time, name));
        }
        if with_grid {
            let name = format!("grid_{k:06}.vts");
            let mut c = Vec::with_capacity(g.node_count());
            for j in 0..g.ny {
                for i in 0..g.nx {
                    let (x, y) = (g.node_x(i), g.node_y(j));
                    let r2 = (x - HOT.0).powi(2) + (y - HOT.1).powi(2);
                    c.push((k + 1) as f64 * (-r2 / 2.0).exp());
                }
            }
            let parent = vec![-1; g.node_count()];
            write_vts(
                &dir.join(&name),
                &g,
                &[
                    GridField {
                        name: "c",
                        data: FieldData::F64(&c),
                    },
                    GridField {
                        name: "parent",
                        data: FieldData::I32(&parent),
                    },
                ],
            )
            .unwrap();
            grids.push((time, name));
        }
    }
    let entries = |v: &[(f64, String)]| -> Vec<(f64, String)> { v.to_vec() };
    if with_cells {
        let e = entries(&cells);
        let e: Vec<(f64, &str)> = e.iter().map(|(t, n)| (*t, n.as_str())).collect();
        write_pvd(&dir.join("cells.pvd"), &e).unwrap();
    }
    if with_grid {
        let e = entries(&grids);
        let e: Vec<(f64, &str)> = e.iter().map(|(t, n)| (*t, n.as_str())).collect();
        write_pvd(&dir.join("grid.pvd"), &e).unwrap();
    }
}

struct Image {
    w: u32,
    h: u32,
    rgb: Vec<u8>,
}

impl Image {
    fn read(path: &Path) -> Image {
        let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
        let mut reader = png::Decoder::new(file).read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb, "{}", path.display());
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        buf.truncate(info.buffer_size());
        Image {
            w: info.width,
            h: info.height,
            rgb: buf,
        }
    }

    fn at(&self, (x, y): (i32, i32)) -> [u8; 3] {
        assert!(x >= 0 && y >= 0 && (x as u32) < self.w && (y as u32) < self.h);
        let k = 3 * (y as usize * self.w as usize + x as usize);
        [self.rgb[k], self.rgb[k + 1], self.rgb[k + 2]]
    }
}

/// Whether `c` is one of the map's entries `k - 1 ..= k + 1` (the bar's quantisation).
fn near_entry(map: ColourMap, c: [u8; 3], k: usize) -> bool {
    (k.saturating_sub(1)..=(k + 1).min(255)).any(|j| map.entry(j) == c)
}

const VIRIDIS_TOP: [u8; 3] = [0xfd, 0xe7, 0x25];
const VIRIDIS_BOTTOM: [u8; 3] = [0x44, 0x01, 0x54];

#[test]
fn colour_maps_and_palette_have_their_published_ends() {
    assert_eq!(ColourMap::Viridis.colour(1.0), VIRIDIS_TOP);
    assert_eq!(ColourMap::Viridis.colour(0.0), VIRIDIS_BOTTOM);
    assert_eq!(ColourMap::Viridis.colour(0.5), [0x21, 0x91, 0x8c]);
    assert_eq!(ColourMap::Plasma.colour(0.0), [0x0d, 0x08, 0x87]);
    assert_eq!(ColourMap::Plasma.colour(1.0), [0xf0, 0xf9, 0x21]);
    // Okabe-Ito orange, sky blue, bluish green; the palette repeats after eight.
    assert_eq!(type_colour(0), [0xe6, 0x9f, 0x00]);
    assert_eq!(type_colour(1), [0x56, 0xb4, 0xe9]);
    assert_eq!(type_colour(2), [0x00, 0x9e, 0x73]);
    assert_eq!(type_colour(8), type_colour(0));
    assert_eq!(type_colour(-1), type_colour(7));
    // Viridis gets lighter all the way (its luminance rises monotonically).
    let lum = |c: [u8; 3]| 0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64;
    for k in 1..256 {
        assert!(
            lum(ColourMap::Viridis.entry(k)) >= lum(ColourMap::Viridis.entry(k - 1)) - 0.5,
            "entry {k}"
        );
    }
}

#[test]
fn folder_renders_one_picture_per_frame_with_field_and_cell_types() {
    let dir = TempDir::new("full");
    run_folder(&dir.0, true, true);
    let out = dir.0.join("png");
    let opts = RenderOptions {
        style: CellStyle::Fill,
        ..RenderOptions::default()
    };
    let paths = render_folder(&dir.0, &opts, &out).unwrap();
    let names: Vec<String> = paths
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        ["frame_000000.png", "frame_000001.png", "frame_000002.png"]
    );
    let mut listed: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    listed.sort();
    assert_eq!(listed, names, "no temporary files are left behind");

    let t = tissue();
    let last = 2;
    let cells = read_vtp(&dir.0.join(format!("cells_{last:06}.vtp"))).unwrap();
    let grid = read_vts(&dir.0.join(format!("grid_{last:06}.vts"))).unwrap();
    let lay = frame_layout(Some(&cells), Some(&grid), &opts).unwrap();
    let (sx, sy) = lay.scale();
    assert!((sx / sy - 1.0).abs() < 1e-3, "equal aspect: {sx} vs {sy}");
    // The domain shown contains the grid.
    assert!(
        lay.x0 <= -5.0 && lay.x1 >= 5.0 && lay.y0 <= -4.0 && lay.y1 >= 4.0,
        "{lay:?}"
    );

    for (k, p) in paths.iter().enumerate() {
        let img = Image::read(p);
        assert_eq!((img.w, img.h), (1200, 1000));
        let hot = lay.to_pixel(HOT.0, HOT.1);
        // The hot spot lies up and to the right, whatever the layout says.
        assert!(hot.0 > 600 && hot.1 < 500, "hot spot at pixel {hot:?}");
        // One range over all frames: frame k's peak (k + 1) sits at (k + 1) / 3 of the bar.
        let c = img.at(hot);
        let entry = ((k + 1) as f64 / 3.0 * 256.0) as usize;
        assert!(
            near_entry(ColourMap::Viridis, c, entry.min(255)),
            "frame {k}: hot spot colour {c:?}, want entry {entry} {:?}",
            ColourMap::Viridis.entry(entry.min(255))
        );
        if k == last {
            assert_eq!(c, VIRIDIS_TOP);
        }
        // The far corner of the grid is cold.
        assert_eq!(
            img.at(lay.to_pixel(-4.9, -3.9)),
            VIRIDIS_BOTTOM,
            "frame {k}"
        );
        // Each cell is filled with its type's colour.
        for p in 0..t.cell_count() {
            let (cx, cy) = t.centroid(p);
            let ty = t.cell_type[p] as i64;
            assert_eq!(
                img.at(lay.to_pixel(cx, cy)),
                type_colour(ty),
                "frame {k}, cell {p} of type {ty}"
            );
        }
    }
}

#[test]
fn outlines_leave_the_field_visible_inside_cells() {
    let dir = TempDir::new("outline");
    run_folder(&dir.0, true, true);
    let opts = RenderOptions::default(); // Auto: outlines over a field
    let out = dir.0.join("png");
    let paths = render_folder(&dir.0, &opts, &out).unwrap();
    let cells = read_vtp(&dir.0.join("cells_000000.vtp")).unwrap();
    let grid = read_vts(&dir.0.join("grid_000000.vts")).unwrap();
    let lay = frame_layout(Some(&cells), Some(&grid), &opts).unwrap();
    let img = Image::read(&paths[0]);
    let t = tissue();
    for p in 0..t.cell_count() {
        let (cx, cy) = t.centroid(p);
        let c = img.at(lay.to_pixel(cx, cy));
        assert!(
            (0..256).any(|k| ColourMap::Viridis.entry(k) == c),
            "cell {p}'s middle shows {c:?}, not the field"
        );
        assert_ne!(c, type_colour(t.cell_type[p] as i64));
    }
    // The outline of cell 0 is drawn in its type's colour: some pixel on its first edge's
    // midpoint neighbourhood has it.
    let r = t.range(0);
    let (x0, y0) = (t.x[r.start], t.y[r.start]);
    let (x1, y1) = (t.x[r.start + 1], t.y[r.start + 1]);
    let (px, py) = lay.to_pixel((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let found = (-2..=2)
        .flat_map(|dx| (-2..=2).map(move |dy| (px + dx, py + dy)))
        .any(|q| img.at(q) == type_colour(0));
    assert!(found, "no type-0 outline near {:?}", (px, py));
}

#[test]
fn touching_cells_each_show_their_own_outline() {
    // As in a tissue: neighbours 0.01 apart, far less than the outlines' width. Every cell's
    // colour must show all along its edges, not only where no later-drawn neighbour lies.
    let dir = TempDir::new("touching");
    let mut t = Tissue::hexagonal(3, 4, 1.0, -0.5, -0.5, 0.01, 0.3);
    t.cell_type = (0..t.cell_count() as u32).map(|p| p % 3).collect();
    run_folder_of(&dir.0, &t, true, true);
    let opts = RenderOptions::default(); // Auto: outlines over a field
    let paths = render_folder(&dir.0, &opts, &dir.0.join("png")).unwrap();
    let cells = read_vtp(&dir.0.join("cells_000000.vtp")).unwrap();
    let grid = read_vts(&dir.0.join("grid_000000.vts")).unwrap();
    let lay = frame_layout(Some(&cells), Some(&grid), &opts).unwrap();
    let img = Image::read(&paths[0]);
    let px = 1.0 / lay.scale().0;
    for p in 0..t.cell_count() {
        let want = type_colour(t.cell_type[p] as i64);
        let r = t.range(p);
        let (x, y) = (&t.x[r.clone()], &t.y[r]);
        let n = x.len();
        let shown = (0..n)
            .filter(|&i| {
                let j = (i + 1) % n;
                let (ex, ey) = (x[j] - x[i], y[j] - y[i]);
                let l = ex.hypot(ey);
                // The edge's midpoint, 2.5 pixels inside the cell (its outline's middle).
                let (mx, my) = (
                    (x[i] + x[j]) / 2.0 - 2.5 * px * ey / l,
                    (y[i] + y[j]) / 2.0 + 2.5 * px * ex / l,
                );
                let (cx, cy) = lay.to_pixel(mx, my);
                (-1..=1).any(|dx| (-1..=1).any(|dy| img.at((cx + dx, cy + dy)) == want))
            })
            .count();
        assert_eq!(
            shown, n,
            "cell {p}: its type's colour shows at only {shown} of its {n} edges"
        );
    }
}

#[test]
fn cells_coloured_by_a_field_span_the_plasma_map() {
    let dir = TempDir::new("cellsby");
    run_folder(&dir.0, true, false);
    let opts = RenderOptions {
        cells_by: Some("c1".into()),
        ..RenderOptions::default()
    };
    let paths = render_folder(&dir.0, &opts, &dir.0.join("png")).unwrap();
    assert_eq!(paths.len(), FRAMES);
    let cells = read_vtp(&dir.0.join("cells_000001.vtp")).unwrap();
    let lay = frame_layout(Some(&cells), None, &opts).unwrap();
    let img = Image::read(&paths[1]);
    assert_eq!((img.w, img.h), (1200, 1000));
    let t = tissue();
    let n = t.cell_count();
    for p in 0..n {
        let (cx, cy) = t.centroid(p);
        let want = (p as f64 / (n - 1) as f64 * 256.0) as usize;
        let c = img.at(lay.to_pixel(cx, cy));
        assert!(
            near_entry(ColourMap::Plasma, c, want.min(255)),
            "cell {p}: {c:?} is not plasma entry {want}"
        );
    }
    assert_eq!(
        img.at(lay.to_pixel(t.centroid(n - 1).0, t.centroid(n - 1).1)),
        [0xf0, 0xf9, 0x21]
    );
    // Outside the tissue: white background.
    assert_eq!(img.at((lay.left + 2, lay.top + 2)), [255, 255, 255]);
}

#[test]
fn grid_only_and_cells_only_runs_render() {
    let dir = TempDir::new("grid-only");
    run_folder(&dir.0, false, true);
    let paths = render_folder(&dir.0, &RenderOptions::default(), &dir.0.join("png")).unwrap();
    assert_eq!(paths.len(), FRAMES);
    let grid = read_vts(&dir.0.join("grid_000002.vts")).unwrap();
    let lay = frame_layout(None, Some(&grid), &RenderOptions::default()).unwrap();
    let img = Image::read(&paths[2]);
    assert_eq!(img.at(lay.to_pixel(HOT.0, HOT.1)), VIRIDIS_TOP);

    let dir = TempDir::new("cells-only");
    run_folder(&dir.0, true, false);
    let paths = render_folder(&dir.0, &RenderOptions::default(), &dir.0.join("png")).unwrap();
    let cells = read_vtp(&dir.0.join("cells_000000.vtp")).unwrap();
    let lay = frame_layout(Some(&cells), None, &RenderOptions::default()).unwrap();
    let img = Image::read(&paths[0]);
    let t = tissue();
    let (cx, cy) = t.centroid(4);
    // Auto without a grid: filled by type.
    assert_eq!(
        img.at(lay.to_pixel(cx, cy)),
        type_colour(t.cell_type[4] as i64)
    );
    // The plot hugs the tissue: the tissue spans most of the plot's width or height.
    let (sx, _) = lay.scale();
    let span = (lay.x1 - lay.x0) * sx;
    assert!(span > 0.8 * lay.w as f64);
}

#[test]
fn unknown_field_names_list_the_available_ones() {
    let dir = TempDir::new("unknown");
    run_folder(&dir.0, true, true);
    let out = dir.0.join("png");
    let opts = RenderOptions {
        field: Some("morphogen".into()),
        ..RenderOptions::default()
    };
    match render_folder(&dir.0, &opts, &out) {
        Err(RenderError::UnknownField {
            kind: FieldKind::Grid,
            name,
            available,
        }) => {
            assert_eq!(name, "morphogen");
            assert_eq!(available, ["c", "parent"]);
        }
        other => panic!("expected an unknown grid field error, got {other:?}"),
    }
    let e = render_folder(&dir.0, &opts, &out).unwrap_err().to_string();
    assert!(
        e.contains("\"morphogen\"") && e.contains("c, parent"),
        "{e}"
    );
    let opts = RenderOptions {
        cells_by: Some("volume".into()),
        ..RenderOptions::default()
    };
    let e = render_folder(&dir.0, &opts, &out).unwrap_err().to_string();
    assert!(
        e.contains("no cell field \"volume\"")
            && e.contains("area, perimeter, type, neighbours, c1"),
        "{e}"
    );
    // No picture was written.
    let pngs = std::fs::read_dir(&out).map(|d| d.count()).unwrap_or(0);
    assert_eq!(pngs, 0);

    // Asking for a grid field in a run without a grid says so.
    let dir = TempDir::new("unknown-nogrid");
    run_folder(&dir.0, true, false);
    let opts = RenderOptions {
        field: Some("c".into()),
        ..RenderOptions::default()
    };
    let e = render_folder(&dir.0, &opts, &dir.0.join("png")).unwrap_err();
    assert!(e.to_string().contains("wrote no grid"), "{e}");
}

#[test]
fn folders_without_frames_and_unwritable_outputs_are_clear_errors() {
    let dir = TempDir::new("errors");
    let e = render_folder(&dir.0, &RenderOptions::default(), &dir.0.join("png")).unwrap_err();
    assert!(matches!(e, RenderError::NoFrames { .. }), "{e:?}");
    assert!(
        e.to_string().contains("neither cells.pvd nor grid.pvd"),
        "{e}"
    );

    write_pvd(&dir.0.join("cells.pvd"), &[]).unwrap();
    let e = render_folder(&dir.0, &RenderOptions::default(), &dir.0.join("png")).unwrap_err();
    assert!(e.to_string().contains("list no frames"), "{e}");

    let missing = dir.0.join("nowhere");
    let e = render_folder(&missing, &RenderOptions::default(), &dir.0.join("png")).unwrap_err();
    assert!(e.to_string().contains("no such folder"), "{e}");

    // An output "folder" that is a file.
    let run = TempDir::new("errors-run");
    run_folder(&run.0, true, true);
    let file = dir.0.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let e = render_folder(&run.0, &RenderOptions::default(), &file).unwrap_err();
    assert!(matches!(e, RenderError::Unwritable { .. }), "{e:?}");
    assert!(e.to_string().contains(&file.display().to_string()), "{e}");

    // A frame file that is broken: the error names it.
    std::fs::write(run.0.join("grid_000001.vts"), "<VTKFile type=\"Struct").unwrap();
    let e = render_folder(&run.0, &RenderOptions::default(), &run.0.join("png")).unwrap_err();
    assert!(matches!(e, RenderError::Read(_)), "{e:?}");
    assert!(e.to_string().contains("grid_000001.vts"), "{e}");

    // A picture too small to hold its labels.
    let opts = RenderOptions {
        width: 100,
        ..RenderOptions::default()
    };
    let e = render_folder(&run.0, &opts, &run.0.join("png")).unwrap_err();
    assert!(e.to_string().contains("100 x 1000"), "{e}");
}

#[test]
fn all_frames_share_one_domain_and_colour_range() {
    // Cells only; the tissue moves 6 units to the right between the first and last frame.
    let dir = TempDir::new("steady");
    let mut entries = Vec::new();
    for k in 0..FRAMES {
        let mut t = tissue();
        for x in &mut t.x {
            *x += 3.0 * k as f64;
        }
        let name = format!("cells_{k:06}.vtp");
        let n = t.cell_count();
        write_tissue_vtp(&dir.0.join(&name), &t, &vec![0; n], &[]).unwrap();
        entries.push((k as f64, name));
    }
    let e: Vec<(f64, &str)> = entries.iter().map(|(t, n)| (*t, n.as_str())).collect();
    write_pvd(&dir.0.join("cells.pvd"), &e).unwrap();

    let opts = RenderOptions::default();
    let frames = polymorph::io::render::list_frames(&dir.0).unwrap();
    assert_eq!(frames.len(), FRAMES);
    let steady = polymorph::io::render::steady_options(&frames, &opts).unwrap();
    let d = steady.domain.expect("a common domain");
    let first = read_vtp(&dir.0.join("cells_000000.vtp")).unwrap();
    let last = read_vtp(&dir.0.join("cells_000002.vtp")).unwrap();
    for c in [&first, &last] {
        for (&x, &y) in c.x.iter().zip(&c.y) {
            assert!(
                x > d[0] && x < d[1] && y > d[2] && y < d[3],
                "({x}, {y}) outside {d:?}"
            );
        }
    }
    let l0 = frame_layout(Some(&first), None, &steady).unwrap();
    let l2 = frame_layout(Some(&last), None, &steady).unwrap();
    assert_eq!(l0, l2, "the frames have different axes");

    let paths = render_folder(&dir.0, &opts, &dir.0.join("png")).unwrap();
    let img0 = Image::read(&paths[0]);
    let img2 = Image::read(&paths[2]);
    let t = tissue();
    let (cx, cy) = t.centroid(0);
    // Cell 0 where it was at first: filled in frame 0, background in frame 2 (its new place
    // is 6 units on, more than the tissue's width of about 7 minus the cell's own span).
    let at_first = l0.to_pixel(cx, cy);
    assert_eq!(img0.at(at_first), type_colour(0));
    assert_eq!(img2.at(at_first), [255, 255, 255]);
    assert_eq!(img2.at(l0.to_pixel(cx + 6.0, cy)), type_colour(0));
    // Without steady scales each frame frames its own tissue: the pictures' plots differ.
    let own = RenderOptions {
        same_scales_for_all_frames: false,
        ..RenderOptions::default()
    };
    assert_ne!(
        frame_layout(Some(&first), None, &own).unwrap(),
        frame_layout(Some(&last), None, &own).unwrap()
    );
}

/// Writes sample pictures for looking at by eye:
/// `POLYMORPH_RENDER_SAMPLES=/some/dir cargo test --test render -- --ignored`.
#[test]
#[ignore]
fn write_samples_for_looking_at() {
    let Some(out) = std::env::var_os("POLYMORPH_RENDER_SAMPLES") else {
        eprintln!("set POLYMORPH_RENDER_SAMPLES to a folder to write samples");
        return;
    };
    let out = PathBuf::from(out);
    std::fs::create_dir_all(&out).unwrap();
    use polymorph::io::render::render_frame;
    // Tiny coordinates, huge values, a long name, ten types, a wide domain.
    let mut t = Tissue::hexagonal(2, 10, 1e-5, 0.0, 0.0, 5e-7, 3e-6);
    t.cell_type = (0..t.cell_count() as u32).collect();
    let cells_path = out.join("tiny.vtp");
    let n = t.cell_count();
    write_tissue_vtp(&cells_path, &t, &vec![0; n], &[]).unwrap();
    let g = GridMesh {
        nx: 200,
        ny: 40,
        x0: -1e-4,
        y0: -2e-5,
        dx: 1e-6,
        dy: 1e-6,
    };
    let c: Vec<f64> = (0..g.node_count())
        .map(|k| 2.5e6 + 1e6 * ((k % g.nx) as f64 / 20.0).sin())
        .collect();
    let grid_path = out.join("tiny.vts");
    write_vts(
        &grid_path,
        &g,
        &[GridField {
            name: "diffusivity_morphogen",
            data: FieldData::F64(&c),
        }],
    )
    .unwrap();
    let cells = read_vtp(&cells_path).unwrap();
    let grid = read_vts(&grid_path).unwrap();
    let fill = RenderOptions {
        style: CellStyle::Fill,
        ..RenderOptions::default()
    };
    render_frame(
        Some(&cells),
        Some(&grid),
        &fill,
        1234.5678,
        &out.join("wide.png"),
    )
    .unwrap();
    let by_area = RenderOptions {
        cells_by: Some("area".into()),
        ..RenderOptions::default()
    };
    render_frame(
        Some(&cells),
        Some(&grid),
        &by_area,
        3.0e-7,
        &out.join("two_bars.png"),
    )
    .unwrap();
    // A constant field, no cells, a small picture.
    let flat = vec![0.25; g.node_count()];
    write_vts(
        &grid_path,
        &g,
        &[GridField {
            name: "c",
            data: FieldData::F64(&flat),
        }],
    )
    .unwrap();
    let grid = read_vts(&grid_path).unwrap();
    let small = RenderOptions {
        width: 600,
        height: 500,
        ..RenderOptions::default()
    };
    render_frame(None, Some(&grid), &small, 0.0, &out.join("flat_small.png")).unwrap();
    // The synthetic run of the tests, tall cells-only view.
    let dir = out.join("run");
    std::fs::create_dir_all(&dir).unwrap();
    run_folder(&dir, true, true);
    render_folder(&dir, &RenderOptions::default(), &out.join("run_png")).unwrap();
}
