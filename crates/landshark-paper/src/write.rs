//! Writing a [`Reproduction`]: the time series, the figures, claims.json and
//! report.md. Every file is written atomically; existing ones are replaced.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use landshark_plot::{Line, Marker, MarkerShape, Panel, PanelFigure};
use landshark_store::{Format, TrajectoryWriter};

use crate::reproduce::{Reproduction, RowRun};
use crate::table1::{Row, SWITCH};
use crate::PaperError;

const COLORS: [(u8, u8, u8); 4] = [(46, 125, 50), (198, 40, 40), (21, 101, 192), (239, 108, 0)];

/// The simulate spec that reproduces a row, stored in its file's footer.
fn row_spec(row: &Row, rtol: f64, dt: f64) -> String {
    let mut s = format!(
        "# Table 1 row {} ({}), as `landshark simulate` takes it.\n[robot]\nmass_ratio = {}\nlength_ratio = {}\n",
        row.number,
        row.region.label(),
        row.mass_ratio,
        row.length_ratio
    );
    for (i, seg) in row.segments.iter().enumerate() {
        let _ = write!(
            s,
            "\n[[gait]]\namplitude = {}\nomega = {}\n",
            seg.amplitude, seg.omega
        );
        if i + 1 < row.segments.len() {
            let _ = writeln!(s, "until = {:?}", seg.t1);
        }
    }
    let _ = write!(
        s,
        "\n[sim]\nt_end = {:?}\nmodel = \"full\"\noutput_dt = {dt}\nrtol = {rtol:e}\n",
        row.segments.last().map_or(0.0, |x| x.t1)
    );
    s
}

fn write_series(run: &RowRun, path: &Path, rtol: f64, dt: f64) -> Result<(), PaperError> {
    let md = vec![
        ("landshark.command".to_string(), "reproduce".to_string()),
        (
            "landshark.version".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        ),
        ("landshark.spec".to_string(), row_spec(&run.row, rtol, dt)),
        ("landshark.model".to_string(), "full".to_string()),
    ];
    let mut w = TrajectoryWriter::create(path, Format::Parquet, &md, true)?;
    for s in &run.samples {
        w.push(s)?;
    }
    w.finish()?;
    Ok(())
}

fn x_dot_panel(run: &RowRun, color: (u8, u8, u8)) -> Panel {
    let r = &run.row;
    Panel {
        title: format!(
            "Row {}: M2/M1 = {}, L2/L1 = {} ({})",
            r.number,
            r.mass_ratio,
            r.length_ratio,
            r.region.label()
        ),
        x_label: "t [s]".into(),
        y_label: "x_dot of the centre of mass [m/s]".into(),
        lines: vec![Line {
            label: r.gait_text(),
            points: run.samples.iter().map(|s| (s.t, s.velocity()[0])).collect(),
            color,
        }],
        vlines: if r.segments.len() > 1 {
            vec![(SWITCH, "gait switch (t = 10pi)".into())]
        } else {
            vec![]
        },
        markers: vec![],
        equal_aspect: false,
    }
}

/// The joint's path; with `stop`, up to the stop (where the robot rests).
fn path_panel(
    title: String,
    run: &RowRun,
    label: String,
    color: (u8, u8, u8),
    stop: Option<&landshark_dynamics::Sample>,
) -> Panel {
    let start = run.boundaries[0];
    let switch = run.boundaries[1];
    let end = *run.boundaries.last().expect("boundaries");
    let mut markers = vec![
        Marker {
            x: start.joint[0],
            y: start.joint[1],
            label: "start (t = 0)".into(),
            shape: MarkerShape::Circle,
            color: (46, 125, 50),
        },
        Marker {
            x: switch.joint[0],
            y: switch.joint[1],
            label: "gait switch (t = 10pi)".into(),
            shape: MarkerShape::Triangle,
            // Purple: neither path colour (blue, orange), so it shows on both.
            color: (142, 36, 170),
        },
    ];
    let mut points: Vec<(f64, f64)> = run
        .samples
        .iter()
        .filter(|s| stop.is_none_or(|st| s.t < st.t))
        .map(|s| (s.joint[0], s.joint[1]))
        .collect();
    match stop {
        Some(s) => {
            points.push((s.joint[0], s.joint[1]));
            markers.push(Marker {
                x: s.joint[0],
                y: s.joint[1],
                label: format!(
                    "rho = 0 at t = {:.2} s: joint halted, at rest from here on",
                    s.t
                ),
                shape: MarkerShape::Square,
                color: (0, 0, 0),
            });
        }
        None => markers.push(Marker {
            x: end.joint[0],
            y: end.joint[1],
            label: "end (t = 20pi)".into(),
            shape: MarkerShape::Square,
            color: (198, 40, 40),
        }),
    }
    Panel {
        title,
        x_label: "joint x [m]".into(),
        y_label: "joint y [m]".into(),
        lines: vec![Line {
            label,
            points,
            color,
        }],
        vlines: vec![],
        markers,
        equal_aspect: false,
    }
}

/// Names of the files that describe the whole set ([`write`] writes them
/// last).
pub const SUMMARY_FILES: [&str; 2] = ["claims.json", "report.md"];

/// The files written, in order. The summaries ([`SUMMARY_FILES`]) of an
/// earlier run are removed first and this run's written last (report.md
/// the very last), so that a write cut short leaves no report describing
/// files of another run.
pub fn write(repro: &Reproduction, dir: &Path, output_dt: f64) -> Result<Vec<PathBuf>, PaperError> {
    std::fs::create_dir_all(dir).map_err(|e| PaperError::Io(dir.to_path_buf(), e))?;
    for name in SUMMARY_FILES {
        let p = dir.join(name);
        match std::fs::remove_file(&p) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(PaperError::Io(p, e)),
            _ => {}
        }
    }
    let mut written = Vec::new();
    for run in &repro.runs {
        let p = dir.join(format!("table1-row{}.parquet", run.row.number));
        write_series(run, &p, repro.rtol, output_dt)?;
        written.push(p);
    }
    let fig3 = PanelFigure {
        title: "Fig. 3, reproduced: x_dot of the centre of mass of the four Table 1 robots (full model)"
            .into(),
        panels: repro
            .runs
            .iter()
            .zip(COLORS)
            .map(|(r, c)| x_dot_panel(r, c))
            .collect(),
        cols: 2,
        size: (1500, 950),
    };
    let (p, s) = (dir.join("fig3.png"), dir.join("fig3.svg"));
    fig3.render(&p, &s)?;
    written.extend([p, s]);
    let row3 = &repro.runs[2];
    let mut panels = vec![path_panel(
        "Row 3 as printed: the joint (linkage point) in the plane".into(),
        row3,
        row3.row.gait_text(),
        COLORS[2],
        None,
    )];
    if let Some(intent) = repro.intents.iter().find(|i| i.claim == "fig4-stop") {
        panels.push(path_panel(
            format!(
                "Row 3 with second gait {} sin(2t): rho returns to zero, halt",
                intent.amplitude
            ),
            &intent.run,
            intent.run.row.gait_text_with(Some(intent.amplitude)),
            COLORS[3],
            intent.stop.as_ref(),
        ));
    }
    let fig4 = PanelFigure {
        title: "Fig. 4, reproduced: path of the joint of the Table 1 row 3 robot".into(),
        panels,
        cols: 2,
        size: (1500, 620),
    };
    let (p, s) = (dir.join("fig4.png"), dir.join("fig4.svg"));
    fig4.render(&p, &s)?;
    written.extend([p, s]);
    if let Some(f) = &repro.fig6 {
        written.extend(write_fig6(f, dir, output_dt)?);
    }
    let claims = serde_json::to_string_pretty(&repro.claims).expect("claims serialise");
    let p = dir.join("claims.json");
    landshark_store::atomic::write_bytes(&p, format!("{claims}\n").as_bytes(), true)?;
    written.push(p);
    let p = dir.join("report.md");
    let mut report = crate::report::markdown(repro, output_dt);
    if let Some(f) = &repro.fig6 {
        report += &crate::fig6::markdown(f);
    }
    landshark_store::atomic::write_bytes(&p, report.as_bytes(), true)?;
    written.push(p);
    Ok(written)
}

/// Fig. 6: x(t) of the four robots under the ideal, linear (matched and
/// fitted) and Pacejka models; and each slip run's time series.
/// The simulate spec of one Fig. 6 run: the row's, at the tolerance the
/// run had, with the `[slip]` table of the law it ran (every coefficient
/// written out, to the last bit, so that the footer reruns it as it was).
fn slip_spec(row: &crate::table1::Row, run: &crate::fig6::ModelRun, dt: f64) -> String {
    let mut s = row_spec(row, run.rtol, dt);
    if let landshark_dynamics::ModelKind::Slip(law) = run.model {
        let _ = write!(
            s,
            "\n# Fig. 6: {}\n{}",
            run.label,
            landshark_spec::slip::slip_table(&law)
        );
    }
    s
}

fn write_fig6(
    f: &crate::fig6::Fig6,
    dir: &Path,
    output_dt: f64,
) -> Result<Vec<PathBuf>, PaperError> {
    let mut written = Vec::new();
    let colors = [(0, 0, 0), (21, 101, 192), (144, 164, 174), (198, 40, 40)];
    let panels = f
        .robots
        .iter()
        .map(|r| Panel {
            title: format!(
                "Row {}: M2/M1 = {}, L2/L1 = {} ({})",
                r.row.number,
                r.row.mass_ratio,
                r.row.length_ratio,
                r.row.region.label()
            ),
            x_label: "t [s]".into(),
            y_label: "x [m]".into(),
            lines: [&r.ideal, &r.linear, &r.fitted, &r.pacejka]
                .iter()
                .zip(colors)
                .map(|(m, color)| Line {
                    label: m.label.clone(),
                    points: m.samples.iter().map(|s| (s.t, s.x)).collect(),
                    color,
                })
                .collect(),
            vlines: if r.row.segments.len() > 1 {
                vec![(SWITCH, "gait switch (t = 10pi)".into())]
            } else {
                vec![]
            },
            markers: vec![],
            equal_aspect: false,
        })
        .collect();
    let fig = PanelFigure {
        title: format!(
            "Fig. 6, reproduced: x of the centre of mass with wheel skid ({} surface)",
            f.surface
        ),
        panels,
        cols: 2,
        size: (1500, 950),
    };
    let (p, s) = (dir.join("fig6.png"), dir.join("fig6.svg"));
    fig.render(&p, &s)?;
    written.extend([p, s]);
    for r in &f.robots {
        for m in [&r.linear, &r.pacejka] {
            let name = match m.model {
                landshark_dynamics::ModelKind::Slip(law) => law.name(),
                _ => "ideal",
            };
            let p = dir.join(format!("fig6-row{}-{name}.parquet", r.row.number));
            let md = vec![
                ("landshark.command".to_string(), "reproduce".to_string()),
                (
                    "landshark.version".to_string(),
                    env!("CARGO_PKG_VERSION").to_string(),
                ),
                ("landshark.model".to_string(), name.to_string()),
                (
                    "landshark.spec".to_string(),
                    slip_spec(&r.row, m, output_dt),
                ),
            ];
            let mut w = TrajectoryWriter::create_for(
                &landshark_store::trajectory::SLIP_TRAJECTORY,
                &p,
                Format::Parquet,
                &md,
                true,
            )?;
            for s in &m.samples {
                w.push(s)?;
            }
            w.finish()?;
            written.push(p);
        }
    }
    Ok(written)
}
