//! `polymorph::io::render`: pictures of synthetic run folders written with the project's own
//! writers, checked pixel by pixel.

use polymorph::io::cells::write_tissue_vtp;
use polymorph::io::render::{
    CellStyle, ColourMap, DARK_HALO, FieldKind, LIGHT_HALO, MovieFormat, RenderError,
    RenderOptions, Zoom, contrast, frame_layout, halo_for, render_first_and_last, render_folder,
    render_movie, title, type_colour,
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
        // The picture is cut to the plot (the synthetic domain is 10 x 8, the panel holds a
        // colour bar and a legend): the width is the largest allowed.
        assert_eq!((img.w, img.h), (lay.width, lay.height));
        assert_eq!(img.w, 1200);
        assert!(img.h <= 1000, "{}", img.h);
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
    assert_eq!((img.w, img.h), (lay.width, lay.height));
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

/// A run folder of a wide domain, 10 x 2 (x -5 .. 5, y -1 .. 1), one frame: the field rises
/// from west to east (0 to 1), and a small tissue of `cols` x 1 cells sits in the middle.
fn wide_run_folder(dir: &Path) -> Tissue {
    let g = GridMesh {
        nx: 101,
        ny: 21,
        x0: -5.0,
        y0: -1.0,
        dx: 0.1,
        dy: 0.1,
    };
    let c: Vec<f64> = (0..g.node_count())
        .map(|k| (g.node_x(k % g.nx) + 5.0) / 10.0)
        .collect();
    write_vts(
        &dir.join("grid_000000.vts"),
        &g,
        &[GridField {
            name: "c",
            data: FieldData::F64(&c),
        }],
    )
    .unwrap();
    let mut t = Tissue::hexagonal(1, 3, 0.3, -0.45, -0.15, 0.02, 0.1);
    t.cell_type = (0..t.cell_count() as u32).collect();
    let n = t.cell_count();
    write_tissue_vtp(&dir.join("cells_000000.vtp"), &t, &vec![0; n], &[]).unwrap();
    write_pvd(&dir.join("grid.pvd"), &[(0.0, "grid_000000.vts")]).unwrap();
    write_pvd(&dir.join("cells.pvd"), &[(0.0, "cells_000000.vtp")]).unwrap();
    t
}

fn is_viridis(c: [u8; 3]) -> bool {
    (0..256).any(|k| ColourMap::Viridis.entry(k) == c)
}

fn is_dark(c: [u8; 3]) -> bool {
    c.iter().all(|&v| v < 110)
}

#[test]
fn a_wide_domain_gives_a_wide_picture() {
    let dir = TempDir::new("wide");
    wide_run_folder(&dir.0);
    let opts = RenderOptions::default();
    let paths = render_folder(&dir.0, &opts, &dir.0.join("png")).unwrap();
    let img = Image::read(&paths[0]);
    let cells = read_vtp(&dir.0.join("cells_000000.vtp")).unwrap();
    let grid = read_vts(&dir.0.join("grid_000000.vts")).unwrap();
    let lay = frame_layout(Some(&cells), Some(&grid), &opts).unwrap();
    assert_eq!((img.w, img.h), (lay.width, lay.height));
    // The plot keeps the domain's 5:1, and the picture is cut to it: no longer a strip on a
    // 1200 x 1000 canvas.
    let aspect = f64::from(lay.w - 1) / f64::from(lay.h - 1);
    assert!((aspect - 5.0).abs() < 0.05, "plot {} x {}", lay.w, lay.h);
    assert_eq!(img.w, 1200);
    assert!(
        img.h < 400,
        "a 10 x 2 domain's picture is {} x {}",
        img.w,
        img.h
    );
    // Above and below the plot only the title and the axis labels: 169 px at this size
    // (on main, 830 px of white).
    assert!(
        img.h as i32 - lay.h <= 170,
        "a {} px tall plot in a {} px tall picture",
        lay.h,
        img.h
    );
    // More than half the width is plot (the rest: the labels, the colour bar, the legend).
    assert!(
        lay.w as u32 * 2 > img.w,
        "the plot is {} px of {} wide",
        lay.w,
        img.w
    );
    // The field fills the plot: west cold, east hot (a pixel inside the plot's frame).
    assert_eq!(img.at(lay.to_pixel(-4.98, 0.9)), VIRIDIS_BOTTOM);
    assert_eq!(img.at(lay.to_pixel(4.98, -0.9)), VIRIDIS_TOP);

    // A tall domain gives a tall picture: the height is the largest allowed.
    let tall = TempDir::new("tall");
    let g = GridMesh {
        nx: 21,
        ny: 101,
        x0: -1.0,
        y0: -5.0,
        dx: 0.1,
        dy: 0.1,
    };
    let c = vec![0.5; g.node_count()];
    write_vts(
        &tall.0.join("grid_000000.vts"),
        &g,
        &[GridField {
            name: "c",
            data: FieldData::F64(&c),
        }],
    )
    .unwrap();
    write_pvd(&tall.0.join("grid.pvd"), &[(0.0, "grid_000000.vts")]).unwrap();
    let paths = render_folder(&tall.0, &opts, &tall.0.join("png")).unwrap();
    let img = Image::read(&paths[0]);
    assert_eq!(img.h, 1000);
    assert!(
        img.w < 700,
        "a 2 x 10 domain's picture is {} x {}",
        img.w,
        img.h
    );
}

/// The first and last rows of the colour bar right of the plot: the column right of the plot
/// where a row through the plot's middle first meets a viridis colour, followed up and down.
fn bar_rows(img: &Image, lay: &polymorph::io::render::FrameLayout) -> (i32, (i32, i32)) {
    let mid = lay.top + lay.h / 2;
    let x = (lay.left + lay.w + 2..img.w as i32)
        .find(|&x| is_viridis(img.at((x, mid))) && is_viridis(img.at((x + 3, mid))))
        .expect("a colour bar right of the plot")
        + 3;
    let mut top = mid;
    while top > 0 && is_viridis(img.at((x, top - 1))) {
        top -= 1;
    }
    let mut bottom = mid;
    while bottom + 1 < img.h as i32 && is_viridis(img.at((x, bottom + 1))) {
        bottom += 1;
    }
    (x, (top, bottom))
}

#[test]
fn the_colour_bar_is_as_tall_as_the_plot_and_labels_both_ends() {
    for (tag, wide) in [("bar-wide", true), ("bar-square", false)] {
        let dir = TempDir::new(tag);
        if wide {
            wide_run_folder(&dir.0);
        } else {
            run_folder(&dir.0, false, true);
        }
        // Ends that no tick falls on.
        let opts = RenderOptions {
            field_range: Some((0.0137, 2.87)),
            ..RenderOptions::default()
        };
        let paths = render_folder(&dir.0, &opts, &dir.0.join("png")).unwrap();
        let img = Image::read(&paths[0]);
        let grid = read_vts(&dir.0.join("grid_000000.vts")).unwrap();
        let cells = wide.then(|| read_vtp(&dir.0.join("cells_000000.vtp")).unwrap());
        let lay = frame_layout(cells.as_ref(), Some(&grid), &opts).unwrap();
        let (x, (top, bottom)) = bar_rows(&img, &lay);
        // Inside the bar's one-pixel frame, which lies on the plot's first and last rows.
        assert!(
            (top - (lay.top + 1)).abs() <= 1 && (bottom - (lay.top + lay.h - 2)).abs() <= 1,
            "{tag}: the bar spans rows {top}..={bottom}, the plot {}..={}",
            lay.top,
            lay.top + lay.h - 1
        );
        // A label beside each end: dark text pixels right of the bar, level with the end.
        for (end, y) in [("top", lay.top), ("bottom", lay.top + lay.h - 1)] {
            let text = (x + 40..(x + 140).min(img.w as i32))
                .flat_map(|tx| (y - 6..=y + 6).map(move |ty| (tx, ty)))
                .filter(|&(_, ty)| ty >= 0 && ty < img.h as i32)
                .filter(|&q| is_dark(img.at(q)))
                .count();
            assert!(text > 15, "{tag}: no label at the bar's {end} (row {y})");
        }
    }
}

#[test]
fn the_title_names_the_model_the_field_and_the_time() {
    assert_eq!(
        title(Some("french_flag"), Some("m"), None, 3.0),
        "french_flag: m, t = 3"
    );
    assert_eq!(
        title(Some("cell_sorting"), None, Some("area"), 4.0),
        "cell_sorting: cells by area, t = 4"
    );
    assert_eq!(title(None, Some("c"), None, 0.5), "c, t = 0.5");

    // The title is drawn above the plot: a long model name reaches further right.
    let dir = TempDir::new("title");
    run_folder(&dir.0, true, true);
    let grid = read_vts(&dir.0.join("grid_000000.vts")).unwrap();
    let cells = read_vtp(&dir.0.join("cells_000000.vtp")).unwrap();
    let rightmost_text = |name: Option<&str>| -> i32 {
        let opts = RenderOptions {
            title: name.map(str::to_string),
            ..RenderOptions::default()
        };
        let out = dir.0.join(format!("png-{}", name.unwrap_or("none")));
        let paths = render_folder(&dir.0, &opts, &out).unwrap();
        let img = Image::read(&paths[0]);
        let lay = frame_layout(Some(&cells), Some(&grid), &opts).unwrap();
        // Above the plot only: the colour bar's top label is level with the plot's top.
        (lay.left..lay.left + lay.w)
            .filter(|&x| (lay.top - 50..lay.top - 12).any(|y| is_dark(img.at((x, y)))))
            .max()
            .unwrap_or(lay.left)
    };
    let short = rightmost_text(None);
    let long = rightmost_text(Some("a_model_with_a_long_name"));
    assert!(
        long > short + 200,
        "the title with the model's name ends at column {long}, without at {short}"
    );
}

#[test]
fn zoom_tissue_frames_the_cells_and_a_window_is_shown_as_asked() {
    let dir = TempDir::new("zoom");
    let t = wide_run_folder(&dir.0);
    let cells = read_vtp(&dir.0.join("cells_000000.vtp")).unwrap();
    let grid = read_vts(&dir.0.join("grid_000000.vts")).unwrap();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (&x, &y) in t.x.iter().zip(&t.y) {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    let opts = RenderOptions {
        zoom: Zoom::Tissue,
        style: CellStyle::Fill,
        ..RenderOptions::default()
    };
    let lay = frame_layout(Some(&cells), Some(&grid), &opts).unwrap();
    let side = (x1 - x0).max(y1 - y0);
    // The tissue with a margin of a tenth of its larger side (widened along one axis to the
    // picture's equal scales).
    assert!(
        lay.x0 <= x0 - 0.09 * side && lay.x1 >= x1 + 0.09 * side,
        "{lay:?}"
    );
    assert!(
        lay.y0 <= y0 - 0.09 * side && lay.y1 >= y1 + 0.09 * side,
        "{lay:?}"
    );
    let tight_x = (lay.x1 - lay.x0) <= (x1 - x0) + 0.21 * side + 1e-9;
    let tight_y = (lay.y1 - lay.y0) <= (y1 - y0) + 0.21 * side + 1e-9;
    assert!(
        tight_x || tight_y,
        "the zoom does not hug the tissue: {lay:?}"
    );
    let paths = render_folder(&dir.0, &opts, &dir.0.join("png")).unwrap();
    let img = Image::read(&paths[0]);
    for p in 0..t.cell_count() {
        let (cx, cy) = t.centroid(p);
        assert_eq!(
            img.at(lay.to_pixel(cx, cy)),
            type_colour(p as i64),
            "cell {p}"
        );
    }
    // The field is drawn under the zoomed plot too.
    assert!(is_viridis(img.at((lay.left + 2, lay.top + 2))));

    // An explicit window: exactly its x range at this aspect.
    let window = RenderOptions {
        domain: Some([-2.0, 2.0, -1.0, 1.0]),
        ..RenderOptions::default()
    };
    let lay = frame_layout(Some(&cells), Some(&grid), &window).unwrap();
    assert!(
        (lay.x0 + 2.0).abs() < 1e-9 && (lay.x1 - 2.0).abs() < 1e-9,
        "{lay:?}"
    );
    assert!(
        (lay.y0 + 1.0).abs() < 0.01 && (lay.y1 - 1.0).abs() < 0.01,
        "{lay:?}"
    );

    // The command line's words for them.
    use polymorph::cli::render::{ZoomArg, parse_zoom};
    assert_eq!(parse_zoom("tissue"), Ok(ZoomArg::Tissue));
    assert_eq!(parse_zoom("domain"), Ok(ZoomArg::Domain));
    assert_eq!(
        parse_zoom("-2,2,-1,1.5"),
        Ok(ZoomArg::Window([-2.0, 2.0, -1.0, 1.5]))
    );
    assert!(parse_zoom("2,-2,-1,1").unwrap_err().contains("X0 < X1"));
    assert!(parse_zoom("tisue").unwrap_err().contains("tissue"));
}

#[test]
fn cell_types_are_drawn_in_the_colours_the_model_names() {
    // The language: `name: "#rrggbb"` (or "#rgb"); a type without one keeps the palette's.
    use polymorph::lang::check::{Options, check_source};
    let flag = std::fs::read_to_string("models/french_flag.pm").unwrap();
    let line = flag
        .lines()
        .find(|l| l.starts_with("cell types"))
        .unwrap()
        .to_string();
    let with = |types: &str| flag.replace(&line, types);
    let file = Path::new("models/french_flag.pm");
    let checked = check_source(
        &with(r##"cell types { blue: "#1F77b4", white: "#fff", red }"##),
        file,
        &Options::default(),
    );
    let ir = checked.ir.expect("the model checks");
    assert_eq!(
        ir.cell_type_colours,
        [Some([0x1f, 0x77, 0xb4]), Some([255, 255, 255]), None]
    );
    assert_eq!(
        ir.cell_type_labels(),
        ["blue (#1f77b4)", "white (#ffffff)", "red"]
    );
    let checked = check_source(
        &with(r#"cell types { blue: "bleu", white, red }"#),
        file,
        &Options::default(),
    );
    assert!(checked.ir.is_none());
    let d = &checked.diagnostics[0];
    assert_eq!(d.code, "pm::bad-value");
    assert!(
        d.message.contains("\"bleu\" is not a colour"),
        "{}",
        d.message
    );
    // The bundled french flag is blue, white and red.
    let ir = check_source(&flag, file, &Options::default()).ir.unwrap();
    let [blue, white, red] = [0, 1, 2].map(|k| ir.cell_type_colours[k].unwrap());
    assert!(blue[2] > blue[0] && red[0] > red[2] && white.iter().all(|&v| v > 200));

    // The pictures: filled cells in the chosen colours, the palette where none is chosen.
    let dir = TempDir::new("type-colours");
    run_folder(&dir.0, true, true);
    let chosen = [Some([0x1f, 0x77, 0xb4]), Some([255, 255, 255]), None];
    let opts = RenderOptions {
        style: CellStyle::Fill,
        type_colours: chosen.to_vec(),
        ..RenderOptions::default()
    };
    let paths = render_folder(&dir.0, &opts, &dir.0.join("png")).unwrap();
    let cells = read_vtp(&dir.0.join("cells_000000.vtp")).unwrap();
    let grid = read_vts(&dir.0.join("grid_000000.vts")).unwrap();
    let lay = frame_layout(Some(&cells), Some(&grid), &opts).unwrap();
    let img = Image::read(&paths[0]);
    let t = tissue();
    for p in 0..t.cell_count() {
        let ty = t.cell_type[p] as usize;
        let want = chosen[ty].unwrap_or_else(|| type_colour(ty as i64));
        let (cx, cy) = t.centroid(p);
        assert_eq!(img.at(lay.to_pixel(cx, cy)), want, "cell {p} of type {ty}");
    }

    // Outlines over the heat map: each over the halo that contrasts more with it.
    assert_eq!(halo_for([255, 255, 255]), DARK_HALO);
    assert_eq!(halo_for([0xf0, 0xe4, 0x42]), DARK_HALO);
    assert_eq!(halo_for([0, 0, 0x80]), LIGHT_HALO);
    for c in (0..8)
        .map(type_colour)
        .chain([[0x1f, 0x77, 0xb4], [255, 255, 255]])
    {
        assert!(
            contrast(c, halo_for(c)) >= 4.5,
            "{c:?} on {:?}",
            halo_for(c)
        );
    }
    let navy = RenderOptions {
        type_colours: vec![Some([0, 0, 0x80]); 3],
        ..RenderOptions::default()
    };
    let paths = render_folder(&dir.0, &navy, &dir.0.join("png-navy")).unwrap();
    let img = Image::read(&paths[0]);
    let lay = frame_layout(Some(&cells), Some(&grid), &navy).unwrap();
    // Along cell 0's first edge, inwards: the light halo, then the navy line.
    let r = t.range(0);
    let (ax, ay, bx, by) = (
        t.x[r.start],
        t.y[r.start],
        t.x[r.start + 1],
        t.y[r.start + 1],
    );
    let (mx, my) = ((ax + bx) / 2.0, (ay + by) / 2.0);
    let (cx, cy) = t.centroid(0);
    let l = (cx - mx).hypot(cy - my);
    let px = 1.0 / lay.scale().0;
    let seen: Vec<[u8; 3]> = (0..8)
        .map(|k| {
            let d = k as f64 * px;
            img.at(lay.to_pixel(mx + d * (cx - mx) / l, my + d * (cy - my) / l))
        })
        .collect();
    assert!(
        seen.contains(&LIGHT_HALO),
        "no light halo at cell 0's edge: {seen:?}"
    );
    assert!(
        seen.contains(&[0, 0, 0x80]),
        "no navy outline at cell 0's edge: {seen:?}"
    );
}

#[test]
fn a_movie_has_every_frame_and_pictures_are_deterministic() {
    let dir = TempDir::new("movie");
    run_folder(&dir.0, true, true);
    let opts = RenderOptions::default();
    let movie = render_movie(&dir.0, &opts, &dir.0.join("m"), MovieFormat::Apng, 5).unwrap();
    assert_eq!(movie.frames, FRAMES);
    assert_eq!(movie.path, dir.0.join("m").join("animation.png"));
    let file = std::io::BufReader::new(std::fs::File::open(&movie.path).unwrap());
    let mut reader = png::Decoder::new(file).read_info().unwrap();
    let actl = reader.info().animation_control.expect("an animated PNG");
    assert_eq!(actl.num_frames as usize, FRAMES);
    assert_eq!(actl.num_plays, 0, "it loops");
    let (w, h) = (reader.info().width, reader.info().height);
    assert_eq!((w, h), (movie.width, movie.height));
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let mut decoded = 0;
    let mut last = Vec::new();
    while let Ok(info) = reader.next_frame(&mut buf) {
        assert_eq!((info.width, info.height), (w, h));
        let fc = reader
            .info()
            .frame_control
            .expect("a frame control per frame");
        assert_eq!((fc.delay_num, fc.delay_den), (1, 5));
        decoded += 1;
        last = buf[..info.buffer_size()].to_vec();
    }
    assert_eq!(decoded, FRAMES);
    // Its last frame is the last picture, pixel for pixel.
    let pictures = render_folder(&dir.0, &opts, &dir.0.join("png")).unwrap();
    assert_eq!(last, Image::read(&pictures[FRAMES - 1]).rgb);

    // The same input gives the same bytes, whether drawn alone or among others.
    let again = render_folder(&dir.0, &opts, &dir.0.join("png2")).unwrap();
    for (a, b) in pictures.iter().zip(&again) {
        assert_eq!(
            std::fs::read(a).unwrap(),
            std::fs::read(b).unwrap(),
            "{a:?}"
        );
    }
    let movie2 = render_movie(&dir.0, &opts, &dir.0.join("m2"), MovieFormat::Apng, 5).unwrap();
    assert_eq!(
        std::fs::read(&movie.path).unwrap(),
        std::fs::read(&movie2.path).unwrap()
    );
    let ends = render_first_and_last(&dir.0, &opts, &dir.0.join("ends")).unwrap();
    let names: Vec<_> = ends
        .iter()
        .map(|p| p.file_name().unwrap().to_owned())
        .collect();
    assert_eq!(names, ["frame_000000.png", "frame_000002.png"]);
}

fn polymorph(args: &[&str], env: &[(&str, &str)]) -> (i32, String) {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_polymorph"));
    cmd.current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .env("NO_COLOR", "1");
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd.output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr),
    )
}

#[test]
fn a_run_ends_with_its_first_and_last_frame_drawn() {
    let dir = TempDir::new("end-of-run");
    let out = dir.0.join("flag");
    let o = out.to_str().unwrap();
    let args = [
        "run",
        "models/french_flag.pm",
        "--end",
        "0.002",
        "--frames",
        "2",
    ];
    let (code, text) = polymorph(&[&args[..], &["-o", o]].concat(), &[]);
    assert_eq!(code, 0, "{text}");
    let first = out.join("frame_000000.png");
    let last = out.join("frame_000002.png");
    assert!(first.is_file() && last.is_file(), "{text}");
    assert!(!out.join("frame_000001.png").exists());
    // What it says: the cells per type, the files, the pictures, the command for the rest.
    for want in [
        "cells at t = 0.002: 72 (blue 0, white 0, red 72)",
        "3 cells_*.vtp, 3 grid_*.vts, cells.pvd, checkpoint.bin, final.off, grid.pvd, run.json, summary.csv, 2 frame_*.png: ",
        &format!("pictures: {}, {}", first.display(), last.display()),
        &format!("every frame: polymorph render {o}"),
    ] {
        assert!(text.contains(want), "no `{want}` in:\n{text}");
    }
    // The model's colours are in run.json, and the picture is the domain's shape (12 x 6).
    let manifest = std::fs::read_to_string(out.join("run.json")).unwrap();
    assert!(manifest.contains("\"cell_type_colours\""), "{manifest}");
    let opts = polymorph::cli::render::options_for_run(&out);
    assert_eq!(opts.title.as_deref(), Some("french_flag"));
    assert_eq!(opts.type_names, ["blue", "white", "red"]);
    assert!(opts.type_colours.iter().all(Option::is_some));
    let img = Image::read(&last);
    assert_eq!(img.w, 1200);
    assert!(img.h < 800, "{} x {}", img.w, img.h);

    // --no-pictures draws none; --quiet says only the run's own line.
    let out2 = dir.0.join("flag2");
    let o2 = out2.to_str().unwrap();
    let (code, text) = polymorph(
        &[&args[..], &["-o", o2, "--no-pictures", "--quiet"]].concat(),
        &[],
    );
    assert_eq!(code, 0, "{text}");
    assert!(!out2.join("frame_000000.png").exists());
    assert!(!text.contains("pictures:"), "{text}");

    // `render --animate` on the run; an MP4 without ffmpeg is a clear I/O error.
    let (code, text) = polymorph(&["render", o, "--animate"], &[]);
    assert_eq!(code, 0, "{text}");
    assert!(out.join("animation.png").is_file(), "{text}");
    assert!(text.contains("3 frames"), "{text}");
    let (code, text) = polymorph(
        &["render", o, "--animate", "--mp4"],
        &[("PATH", "/nonexistent")],
    );
    assert_eq!(code, 4, "{text}");
    assert!(text.contains("ffmpeg is not on the PATH"), "{text}");
    assert!(!out.join("animation.mp4").exists());
}
