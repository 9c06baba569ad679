//! How the cost grows with the tissue: sheets of 1,000, 10,000 and 100,000 hexagonal cells with
//! the default scene's chemistry on grids of the same spacing, at 1 and 2 threads.
//!
//! cargo run --release --example scale -- -o docs/performance
//!
//! Each measurement runs in its own process (`--one ROWS COLS NODES STEPS THREADS`), so that
//! its peak resident memory is its own. Writes `scaling.csv`, `scaling.md` and `scaling.png`.
//! `--replot` redraws the table and the plot from an existing `scaling.csv`.

mod model;

use plotters::prelude::*;
use polymorph::lang::check::{Options, check_source};
use polymorph::sim::engine::Engine;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// (rows, cols, grid nodes per side, timed steps).
const SHEETS: [(usize, usize, usize, usize); 3] =
    [(32, 32, 0, 400), (100, 100, 0, 40), (316, 316, 2048, 10)];

const STAGES: [&str; 5] = ["mechanics", "scatter", "chemistry", "gather", "rules"];

const MECHANICS: [&str; 5] = ["remesh", "forces", "contact", "integrate", "topology"];

fn mechanics_parts(t: &polymorph::mechanics::step::Timers) -> [f64; 5] {
    [t.remesh, t.forces, t.contact, t.integrate, t.topology].map(|d| d.as_secs_f64())
}

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct Measured {
    cells: usize,
    vertices: usize,
    nodes: usize,
    /// Grid nodes inside cells (the cells' total area over the node area).
    inside_nodes: f64,
    species: usize,
    threads: usize,
    steps: usize,
    setup_s: f64,
    wall_s: f64,
    /// Wall seconds per stage, in the order of `STAGES`.
    stage_s: Vec<f64>,
    /// The mechanics stage's parts, in the order of `MECHANICS`.
    mechanics_s: Vec<f64>,
    peak_rss_mb: f64,
}

fn peak_rss_mb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn one(rows: usize, cols: usize, nodes: usize, steps: usize, threads: usize) -> Res<Measured> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let text = model::model(rows, cols, nodes);
    let checked = check_source(&text, Path::new("scale.pm"), &Options::default());
    let Some(ir) = checked.ir else {
        return Err(format!("the scale model does not check: {:?}", checked.diagnostics).into());
    };
    let species = ir.species.len();
    pool.install(|| {
        let started = Instant::now();
        let mut e = Engine::new(ir, 1, true).map_err(|e| e.to_string())?;
        // Two steps before timing: the first step's allocations are not the steady cost.
        for _ in 0..2 {
            e.advance()?;
        }
        let setup_s = started.elapsed().as_secs_f64();
        let before = e.timers.clone();
        let mech_before = mechanics_parts(&e.mechanics.timers);
        let started = Instant::now();
        for _ in 0..steps {
            e.advance()?;
        }
        let wall_s = started.elapsed().as_secs_f64();
        let after = e.timers.entries();
        let before = before.entries();
        let stage_s = STAGES
            .iter()
            .map(|s| {
                let k = after.iter().position(|(n, _)| n == s).expect("a stage");
                (after[k].1 - before[k].1).as_secs_f64()
            })
            .collect();
        let mechanics_s = mechanics_parts(&e.mechanics.timers)
            .iter()
            .zip(mech_before)
            .map(|(a, b)| a - b)
            .collect();
        let t = &e.tissue;
        let area: f64 = (0..t.cell_count()).map(|p| t.area(p)).sum();
        Ok(Measured {
            cells: t.cell_count(),
            vertices: t.vertex_count(),
            nodes: nodes * nodes,
            inside_nodes: area / (model::DX * model::DX),
            species,
            threads,
            steps,
            setup_s,
            wall_s,
            stage_s,
            mechanics_s,
            peak_rss_mb: peak_rss_mb(),
        })
    })
}

/// Per-step figures: ns per vertex-step (whole step, mechanics), per node-step per species
/// (chemistry), per inside node (scatter).
fn per_unit(m: &Measured) -> [f64; 4] {
    let steps = m.steps as f64;
    let ns = |s: f64| s * 1e9 / steps;
    [
        ns(m.wall_s) / m.vertices as f64,
        ns(m.stage_s[0]) / m.vertices as f64,
        ns(m.stage_s[2]) / (m.nodes * m.species) as f64,
        ns(m.stage_s[1]) / m.inside_nodes,
    ]
}

fn table(rows: &[Measured]) -> String {
    let mut s = String::from(
        "| cells | vertices | grid | threads | steps/s | ns per vertex-step (step) | mechanics ns per vertex-step | chemistry ns per node-step per species | scatter ns per inside node | peak RSS MB | bytes per vertex |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for m in rows {
        let [step, mech, chem, scat] = per_unit(m);
        let side = (m.nodes as f64).sqrt() as usize;
        s += &format!(
            "| {} | {} | {side} x {side} | {} | {:.1} | {step:.0} | {mech:.0} | {chem:.1} | {scat:.1} | {:.0} | {:.0} |\n",
            m.cells,
            m.vertices,
            m.threads,
            m.steps as f64 / m.wall_s,
            m.peak_rss_mb,
            m.peak_rss_mb * 1048576.0 / m.vertices as f64,
        );
    }
    s += "\nThe mechanics stage by part, ns per vertex-step:\n\n| cells | threads |";
    for p in MECHANICS {
        s += &format!(" {p} |");
    }
    s += "\n| --- | --- |";
    for _ in MECHANICS {
        s += " --- |";
    }
    s += "\n";
    for m in rows {
        s += &format!("| {} | {} |", m.cells, m.threads);
        for v in &m.mechanics_s {
            s += &format!(" {:.0} |", v * 1e9 / (m.steps * m.vertices) as f64);
        }
        s += "\n";
    }
    s += "\nParallel speed-up (1-thread time over 2-thread time) per stage:\n\n| cells | step |";
    for st in STAGES {
        s += &format!(" {st} |");
    }
    s += "\n| --- | --- |";
    for _ in STAGES {
        s += " --- |";
    }
    s += "\n";
    for a in rows.iter().filter(|m| m.threads == 1) {
        if let Some(b) = rows
            .iter()
            .find(|m| m.threads == 2 && m.vertices == a.vertices)
        {
            s += &format!("| {} | {:.2} |", a.cells, a.wall_s / b.wall_s);
            for (x, y) in a.stage_s.iter().zip(&b.stage_s) {
                s += &format!(" {:.2} |", x / y);
            }
            s += "\n";
        }
    }
    s
}

fn plot(path: &Path, rows: &[Measured]) -> Res<()> {
    let (w, h) = (900u32, 560u32);
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "cost per unit of work against tissue size",
                ("sans-serif", 22),
            )
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(
                (500f64..200_000f64).log_scale(),
                (0.2f64..2000f64).log_scale(),
            )?;
        chart.configure_mesh().x_desc("cells").y_desc("ns").draw()?;
        let series: [(&str, usize, RGBColor); 4] = [
            ("whole step, per vertex", 0, BLACK),
            ("mechanics, per vertex", 1, BLUE),
            ("chemistry, per node and species", 2, RED),
            ("scatter, per inside node", 3, GREEN),
        ];
        for threads in [1, 2] {
            for (name, k, colour) in series {
                let pts: Vec<(f64, f64)> = rows
                    .iter()
                    .filter(|m| m.threads == threads)
                    .map(|m| (m.cells as f64, per_unit(m)[k]))
                    .collect();
                let style = if threads == 2 {
                    colour.stroke_width(2)
                } else {
                    colour.mix(0.5).stroke_width(1)
                };
                let label = format!(
                    "{name}, {threads} thread{}",
                    if threads == 2 { "s" } else { "" }
                );
                chart
                    .draw_series(LineSeries::new(pts.clone(), style))?
                    .label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, style.filled())))?;
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()?;
        root.present()?;
    }
    polymorph::io::render::write_png(path, &rgb, w, h)?;
    Ok(())
}

/// The rows of a `scaling.csv` written by this program.
fn read_csv(path: &Path) -> Res<Vec<Measured>> {
    let text = std::fs::read_to_string(path)?;
    let mut rows = Vec::new();
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line
            .split(',')
            .map(|x| x.parse())
            .collect::<Result<_, _>>()?;
        let (ns, nm) = (STAGES.len(), MECHANICS.len());
        if v.len() != 9 + ns + nm + 1 {
            return Err(format!(
                "{}: a row of {} values, not {}",
                path.display(),
                v.len(),
                10 + ns + nm
            )
            .into());
        }
        rows.push(Measured {
            cells: v[0] as usize,
            vertices: v[1] as usize,
            nodes: v[2] as usize,
            inside_nodes: v[3],
            species: v[4] as usize,
            threads: v[5] as usize,
            steps: v[6] as usize,
            setup_s: v[7],
            wall_s: v[8],
            stage_s: v[9..9 + ns].to_vec(),
            mechanics_s: v[9 + ns..9 + ns + nm].to_vec(),
            peak_rss_mb: v[9 + ns + nm],
        });
    }
    Ok(rows)
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--one") {
        let n: Vec<usize> = args[1..]
            .iter()
            .map(|a| a.parse())
            .collect::<Result<_, _>>()?;
        let [rows, cols, nodes, steps, threads] = n[..] else {
            return Err("usage: scale --one ROWS COLS NODES STEPS THREADS".into());
        };
        println!(
            "{}",
            serde_json::to_string(&one(rows, cols, nodes, steps, threads)?)?
        );
        return Ok(());
    }
    let mut out = PathBuf::from("docs/performance");
    let mut largest = SHEETS.len();
    let mut replot = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "-o" => out = it.next().ok_or("-o needs a folder")?.into(),
            "--up-to-10k" => largest = 2,
            "--replot" => replot = true,
            other => {
                return Err(format!(
                    "unknown argument `{other}`; usage: scale [-o DIR] [--up-to-10k] [--replot]"
                )
                .into());
            }
        }
    }
    std::fs::create_dir_all(&out)?;
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| "the bundled font does not load")?;
    if replot {
        // The table and plot again from DIR/scaling.csv, without measuring.
        let rows = read_csv(&out.join("scaling.csv"))?;
        std::fs::write(out.join("scaling.md"), table(&rows))?;
        plot(&out.join("scaling.png"), &rows)?;
        return Ok(());
    }
    let me = std::env::current_exe()?;
    let mut rows = Vec::new();
    for &(r, c, nodes, steps) in &SHEETS[..largest] {
        let nodes = if nodes == 0 {
            model::nodes_for(r, c)
        } else {
            nodes
        };
        for threads in [1, 2] {
            let o = Command::new(&me)
                .args(["--one", &r.to_string(), &c.to_string(), &nodes.to_string()])
                .args([steps.to_string(), threads.to_string()])
                .output()?;
            if !o.status.success() {
                return Err(format!(
                    "{r} x {c} cells at {threads} threads failed: {}",
                    String::from_utf8_lossy(&o.stderr)
                )
                .into());
            }
            let m: Measured = serde_json::from_slice(&o.stdout)?;
            let [step, mech, chem, scat] = per_unit(&m);
            eprintln!(
                "{} cells, {} vertices, {threads} thread(s): {step:.0} ns/vertex-step (mechanics {mech:.0}), chemistry {chem:.1} ns/node-step/species, scatter {scat:.1} ns/inside node, {:.0} MB",
                m.cells, m.vertices, m.peak_rss_mb
            );
            rows.push(m);
        }
    }
    let mut csv =
        String::from("cells,vertices,nodes,inside_nodes,species,threads,steps,setup_s,wall_s");
    for s in STAGES {
        csv += &format!(",{s}_s");
    }
    for s in MECHANICS {
        csv += &format!(",mechanics_{s}_s");
    }
    csv += ",peak_rss_mb\n";
    for m in &rows {
        csv += &format!(
            "{},{},{},{},{},{},{},{},{}",
            m.cells,
            m.vertices,
            m.nodes,
            m.inside_nodes,
            m.species,
            m.threads,
            m.steps,
            m.setup_s,
            m.wall_s
        );
        for s in &m.stage_s {
            csv += &format!(",{s}");
        }
        for s in &m.mechanics_s {
            csv += &format!(",{s}");
        }
        csv += &format!(",{}\n", m.peak_rss_mb);
    }
    std::fs::write(out.join("scaling.csv"), csv)?;
    std::fs::write(out.join("scaling.md"), table(&rows))?;
    plot(&out.join("scaling.png"), &rows)?;
    println!("{}", table(&rows));
    Ok(())
}
