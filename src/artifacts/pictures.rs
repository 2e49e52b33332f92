//! Pictures of a recorded run: `trajectory.png` (wgpu), `charts/*.png` (plotters, CPU) and
//! the frame sequence `frames/frame_NNNNNN.png`.

use super::{ADAPTER_HINT, CHARTS_DIR, FRAMES_DIR, FrameSize, PictureArgs, TRAJECTORY_FILE};
use crate::record::{Records, RunHeader};
use crate::scene::{Body, ColumnRange, SceneSpec, monitored_states};
use anyhow::{Context, Result, bail};
use flatbed_render::Polyline;
use flatbed_render::glam::{Quat, Vec3};
use flatbed_render::{
    Bounds, Color, GridPlane, Image, LegendEntry, Marker, Panel, RenderError, RenderSize, Renderer,
    ResidualChart, Series, SeriesStyle, Signature, SignatureTable, StateChart, Tank, TankComponent,
    TankGeometry, TankScene, Vehicle, VehicleScene, VehicleShape, palette, residual_chart,
    signature_table, state_chart,
};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What [`write_pictures`] wrote.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PictureReport {
    /// `trajectory.png`, unless there was no graphics adapter.
    pub trajectory: Option<PathBuf>,
    /// The charts written.
    pub charts: Vec<PathBuf>,
    /// Number of frames written (0 without `--frames`).
    pub frames: usize,
    /// Frames per second of wall time spent rendering them (0 without frames).
    pub frames_per_s: f64,
    /// Why the 3D pictures were skipped, if they were.
    pub skipped_3d: Option<String>,
}

impl PictureReport {
    /// The line people read about the frames, naming them where they end up: `run_dir` is the
    /// run's final directory (a run writes into `<dir>.partial` and renames it when complete),
    /// `fps` the video rate. `None` without frames.
    pub fn frames_line(&self, run_dir: &Path, fps: u32) -> Option<String> {
        (self.frames > 0).then(|| {
            let frames = run_dir.join(FRAMES_DIR);
            format!(
                "{} frames in {} ({:.1} frames/s); video: ffmpeg -framerate {fps} -i \
                 {}/frame_%06d.png -pix_fmt yuv420p run.mp4",
                self.frames,
                frames.display(),
                self.frames_per_s,
                frames.display()
            )
        })
    }
}

fn render_size(s: FrameSize) -> RenderSize {
    RenderSize::new(s.width, s.height)
}

/// A renderer for `size` with `samples` MSAA samples, or the one-line reason there is none.
pub fn trajectory_renderer(size: FrameSize, samples: u32) -> Result<Renderer, String> {
    Renderer::with_samples(render_size(size), samples).map_err(|e| match e {
        RenderError::NoAdapter { reason } => format!(
            "no graphics adapter ({reason}); install {ADAPTER_HINT} (CPU rasteriser) \
             or set WGPU_BACKEND=gl"
        ),
        other => other.to_string(),
    })
}

/// Writes the charts, `trajectory.png` and (with `args.frames`) the frames into `dir`.
///
/// Without a graphics adapter the 3D pictures are skipped with one line on stderr; then,
/// if `frames_required` and `args.frames`, an error is returned after the charts are
/// written (`flatbed render --frames` has nothing else to do).
pub fn write_pictures(
    dir: &Path,
    data: &Records,
    args: &PictureArgs,
    frames_required: bool,
) -> Result<PictureReport> {
    let mut report = PictureReport {
        charts: write_charts(dir, data)?,
        ..Default::default()
    };
    if data.rows() == 0 {
        eprintln!("note: the run recorded no ticks; skipping {TRAJECTORY_FILE} and frames");
        return Ok(report);
    }
    // A header whose scene does not fit its states is skipped like a missing adapter.
    match drawable(&data.header).and_then(|()| trajectory_renderer(args.size, 4)) {
        Ok(mut r) => {
            let path = dir.join(TRAJECTORY_FILE);
            let image = render_final(&mut r, data)?;
            image.write_png(&path)?;
            report.trajectory = Some(path);
        }
        Err(why) => {
            eprintln!("note: skipping {TRAJECTORY_FILE}: {why}");
            report.skipped_3d = Some(why);
        }
    }
    if args.frames {
        if let Some(why) = &report.skipped_3d {
            if frames_required {
                bail!("cannot write frames: {why}");
            }
            eprintln!("note: skipping frames too");
        } else {
            let mut r = trajectory_renderer(args.size, 1).map_err(anyhow::Error::msg)?;
            let start = Instant::now();
            report.frames = write_frames(dir, data, args, &mut r)?;
            let secs = start.elapsed().as_secs_f64();
            report.frames_per_s = report.frames as f64 / secs.max(1e-9);
        }
    }
    Ok(report)
}

fn onset_detection(data: &Records) -> (Option<f64>, Option<f64>) {
    (
        data.header.first_fault_onset_s(),
        data.events().detection_t_s,
    )
}

/// Writes `charts/residuals.png`, `charts/states.png` and `charts/signature.png`.
pub fn write_charts(dir: &Path, data: &Records) -> Result<Vec<PathBuf>> {
    let charts = dir.join(CHARTS_DIR);
    if data.rows() < 2 {
        eprintln!("note: fewer than two recorded ticks; skipping the charts");
        return Ok(Vec::new());
    }
    let t = data.t();
    let (onset, detection) = onset_detection(data);
    let name = &data.header.scenario;
    let mut written = Vec::new();
    std::fs::create_dir_all(&charts)
        .with_context(|| format!("creating directory {}", charts.display()))?;
    let mut save = |file: &str, image: Image| -> Result<()> {
        let path = charts.join(file);
        image.write_png(&path)?; // the error names the file
        written.push(path);
        Ok(())
    };

    let residuals: Vec<String> = data
        .header
        .residuals
        .iter()
        .map(|r| r.name.clone())
        .collect();
    if !residuals.is_empty() {
        let series = residuals
            .iter()
            .enumerate()
            .map(|(i, r)| Series::new(r, data.normalised(i), palette(i)))
            .collect();
        let mut chart = ResidualChart::new(
            format!("{name}: residuals / threshold (detection outside ±1)"),
            &t,
            series,
        );
        chart.fault_onset = onset;
        chart.detection = detection;
        let h = (90 + 150 * residuals.len() as u32).clamp(400, 2400);
        save("residuals.png", residual_chart(&chart, (1280, h))?)?;
    }

    let panels: Vec<Panel> = chart_states(&data.header)
        .into_iter()
        .map(|k| {
            let s = &data.header.states[k];
            let mut meas = Series::new("measured", data.measured(k), Color::srgb(170, 170, 170));
            meas.width = 1;
            let used = Series::new("used by controller", data.used(k), palette(1))
                .with_style(SeriesStyle::Dotted);
            Panel {
                title: state_title(&s.name),
                y_label: format!("{} [{}]", s.name, s.unit),
                series: vec![
                    meas,
                    used,
                    Series::new("true", data.true_state(k), palette(0)),
                    Series::reference("reference", data.reference(k)),
                ],
            }
        })
        .collect();
    if !panels.is_empty() {
        let h = (90 + 220 * panels.len() as u32).clamp(400, 2400);
        let mut chart = StateChart::new(format!("{name}: states and reference"), &t, panels);
        chart.fault_onset = onset;
        chart.detection = detection;
        save("states.png", state_chart(&chart, (1280, h))?)?;
    }

    if !residuals.is_empty() {
        save(
            "signature.png",
            signature_table(&run_signature(data, &residuals), (1280, 240))?,
        )?;
    }
    Ok(written)
}

/// States drawn in `states.png` (indices): the [monitored ones](monitored_states).
fn chart_states(h: &RunHeader) -> Vec<usize> {
    monitored_states(&h.hypotheses, h.states.len())
}

/// A state's panel title: its name, in Greek where the name spells a Greek letter.
fn state_title(s: &str) -> String {
    match s {
        "psi" => "ψ".into(),
        "theta" => "θ".into(),
        "phi" => "φ".into(),
        _ => s.to_string(),
    }
}

/// The run's fired pattern after the onset (all ticks if no fault was injected) as a
/// one-row signature matrix, with the peak normalised residuals beside it.
fn run_signature(data: &Records, residuals: &[String]) -> SignatureTable {
    let h = &data.header;
    let events = data.events();
    let peaks = data.peaks();
    let (mask, peaks, when) = if h.first_fault_onset_s().is_some() {
        (
            events.fired_after_onset,
            peaks.after_onset,
            "after the onset",
        )
    } else {
        let mask = (0..data.rows()).fold(0u64, |m, i| m | data.fired_at(i));
        (mask, peaks.before_onset, "(no fault injected)")
    };
    SignatureTable {
        title: format!("{}: residuals fired {when}", h.scenario),
        faults: vec![format!(
            "this run → {}",
            h.isolated_label(final_isolated(data))
        )],
        residuals: residuals.to_vec(),
        cells: vec![
            (0..residuals.len())
                .map(|i| {
                    if mask & (1 << i) != 0 {
                        Signature::One
                    } else {
                        Signature::Zero
                    }
                })
                .collect(),
        ],
        peaks: (peaks.len() == residuals.len()).then(|| vec![peaks]),
    }
}

/// The last isolation mask of a run.
fn final_isolated(data: &Records) -> u64 {
    data.rows()
        .checked_sub(1)
        .map_or(0, |i| data.isolated_at(i))
}

/// Whether the 3D pictures can draw a run with this header, or why not.
fn drawable(header: &RunHeader) -> Result<(), String> {
    header
        .scene
        .check_indices(header.states.len(), header.inputs.len())
        .map_err(|e| format!("system `{}`: {e}", header.system))
}

/// Recorded columns the 3D scenes need, as plain vectors.
struct SceneData {
    scene: SceneSpec,
    t: Vec<f64>,
    /// Tanks: true levels, reference levels (m), left to right. Columns: true and reference
    /// values of the drawn states. Vehicle: true and reference world x, y, z (m).
    truth: Vec<Vec<f64>>,
    reference: Vec<Vec<f64>>,
    /// Vehicle: world_from_body per tick (true states).
    attitude: Vec<Quat>,
    /// Vehicle: steering angle per tick (applied input, rad), empty without steering.
    steering: Vec<f64>,
    isolation_t: Option<f64>,
    onset_t: Option<f64>,
    /// The isolated fault's label (e.g. "Fx5"), empty if none.
    isolated: String,
    highlight: Vec<TankComponent>,
    /// Columns: the drawn states and the range of each one's values over the run.
    columns: Vec<(usize, ColumnRange)>,
}

impl SceneData {
    fn new(data: &Records) -> Result<Self> {
        drawable(&data.header).map_err(anyhow::Error::msg)?;
        let h = &data.header;
        let t = data.t();
        let (mut truth, mut reference, mut attitude, mut steering) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut columns = Vec::new();
        match &h.scene {
            SceneSpec::Columns => {
                for k in chart_states(h) {
                    let (x, r) = (data.true_state(k), data.reference(k));
                    columns.push((k, ColumnRange::of(x.iter().chain(&r).copied())));
                    truth.push(x);
                    reference.push(r);
                }
            }
            SceneSpec::Tanks(v) => {
                for &k in &v.levels {
                    truth.push(data.true_state(k));
                    reference.push(data.reference(k));
                }
            }
            SceneSpec::Vehicle {
                position,
                attitude: att,
                steering: steer,
                ..
            } => {
                // The true and reference state columns the scene reads, by state index.
                let mut cols: Vec<Option<[Vec<f64>; 2]>> = vec![None; h.states.len()];
                for c in position {
                    if let crate::scene::Coord::State(k) = *c {
                        cols[k] = Some([data.true_state(k), data.reference(k)]);
                    }
                }
                for k in att.states() {
                    cols[k] = Some([data.true_state(k), data.reference(k)]);
                }
                let cols = &cols;
                let at = |g: usize, i: usize| {
                    move |k: usize| cols[k].as_ref().map_or(f64::NAN, |c| c[g][i])
                };
                for g in 0..2 {
                    let xyz: Vec<Vec<f64>> = position
                        .iter()
                        .map(|c| (0..t.len()).map(|i| c.value(at(g, i))).collect())
                        .collect();
                    if g == 0 {
                        truth = xyz;
                    } else {
                        reference = xyz;
                    }
                }
                attitude = (0..t.len())
                    .map(|i| {
                        let q = att.world_from_body(at(0, i));
                        Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32)
                    })
                    .collect();
                if let Some(u) = steer {
                    steering = data.applied(*u);
                }
            }
        }
        let last = final_isolated(data);
        let highlight = h.scene.isolated_parts(&h.hypotheses, h.states.len(), last);
        Ok(Self {
            scene: h.scene.clone(),
            t,
            truth,
            reference,
            attitude,
            steering,
            isolation_t: data.events().isolation_t_s,
            onset_t: h.first_fault_onset_s(),
            isolated: h.isolated_label(last),
            highlight,
            columns,
        })
    }

    fn rows(&self) -> usize {
        self.t.len()
    }

    /// The vessels (or the generic view's columns) at tick `k`, or `None` for a vehicle.
    fn tank_scene(&self, h: &RunHeader, k: usize) -> Option<TankScene> {
        let isolated = self.isolation_t.is_some_and(|ti| self.t[k] >= ti);
        let reference = |i: usize| Some(self.reference[i][k]).filter(|v| v.is_finite());
        let mut s = match &self.scene {
            SceneSpec::Vehicle { .. } => return None,
            SceneSpec::Tanks(v) => TankScene {
                tanks: v
                    .numbers()
                    .iter()
                    .enumerate()
                    .map(|(i, n)| Tank {
                        reference: reference(i),
                        ..Tank::new(format!("tank {n}"), self.truth[i][k])
                    })
                    .collect(),
                pumps: v
                    .pumps
                    .iter()
                    .map(|p| flatbed_render::Pump { feeds: p.feeds })
                    .collect(),
                geometry: TankGeometry {
                    height: v.height_m,
                    ..Default::default()
                },
                ..Default::default()
            },
            SceneSpec::Columns => TankScene {
                tanks: self
                    .columns
                    .iter()
                    .enumerate()
                    .map(|(i, (state, range))| {
                        let s = &h.states[*state];
                        let (lo, hi) = range.span();
                        let value = self.truth[i][k];
                        Tank {
                            name: state_title(&s.name),
                            level: range.fraction(value),
                            reference: reference(i).map(|r| range.fraction(r)),
                            value: format!("{value:.3} {}", s.unit),
                            caption: format!("{lo:.3} … {hi:.3} {}", s.unit),
                        }
                    })
                    .collect(),
                plumbing: false,
                scale_label: "place in range".into(),
                geometry: TankGeometry {
                    height: 1.0,
                    spacing: 0.6,
                    ..Default::default()
                },
                ..Default::default()
            },
        };
        if isolated {
            s.highlight = self.highlight.clone();
        }
        let truth = match self.scene {
            SceneSpec::Columns => "true value (its place in the range)",
            _ => "water (true level)",
        };
        s.annotations.legend = vec![
            LegendEntry::patch(truth, s.water),
            LegendEntry::line("reference level", s.reference_color, 4.0, false),
        ];
        if let (false, Some(t)) = (self.highlight.is_empty(), self.isolation_t) {
            let label = format!("isolated {} (t = {t:.1} s)", self.isolated);
            s.annotations
                .legend
                .push(LegendEntry::patch(label, s.highlight_color));
        }
        Some(s)
    }

    fn points(cols: &[Vec<f64>]) -> Vec<Vec3> {
        (0..cols[0].len())
            .map(|k| Vec3::new(cols[0][k] as f32, cols[1][k] as f32, cols[2][k] as f32))
            .collect()
    }

    /// First tick at or after `t`.
    fn tick_at(&self, t: f64) -> Option<usize> {
        self.t.iter().position(|tt| *tt >= t)
    }
}

/// The vehicle scene pieces that do not change between frames.
struct VehicleParts {
    reference: Vec<Vec3>,
    run: Vec<Vec3>,
    body: Body,
    /// Drawn reference length (m, [`Vehicle::size`]): the body's own, or larger to stay
    /// legible in the scene.
    size: f32,
    /// The grid's plane: a wall at x for a vehicle moving in a vertical y–z plane (fixed x,
    /// z a state), else the ground.
    plane: GridPlane,
    onset: Option<(usize, Vec3)>,
    isolation: Option<(usize, Vec3)>,
}

impl VehicleParts {
    fn new(d: &SceneData) -> Result<Self> {
        let SceneSpec::Vehicle {
            body,
            position,
            size_m,
            ..
        } = d.scene
        else {
            bail!("not a vehicle scene");
        };
        let reference = SceneData::points(&d.reference);
        let run = SceneData::points(&d.truth);
        let b = Bounds::from_points(reference.iter().chain(&run).copied())
            .unwrap_or(Bounds::new(Vec3::splat(-1.0), Vec3::splat(1.0)));
        // `size_m` as the render shape measures it (a quadrotor: its arm, half of size_m).
        let own = match body {
            Body::Quadrotor => 0.5 * size_m,
            Body::Car | Body::DuctedFan => size_m,
        } as f32;
        let size = own.max(shape(body, 0.0).legible_size(b));
        let plane = match position {
            [
                crate::scene::Coord::Fixed(x),
                _,
                crate::scene::Coord::State(_),
            ] => GridPlane::Wall { x: x as f32 },
            _ => GridPlane::Ground,
        };
        let at = |t: Option<f64>| {
            let k = d.tick_at(t?)?;
            Some((k, run[k]))
        };
        Ok(Self {
            onset: at(d.onset_t),
            isolation: at(d.isolation_t),
            reference,
            run,
            body,
            size,
            plane,
        })
    }

    fn scene(&self, d: &SceneData, k: usize) -> VehicleScene<'_> {
        let mut markers = Vec::new();
        if let Some((ko, p)) = self.onset
            && ko <= k
        {
            markers.push(Marker::fault_onset(p));
        }
        if let Some((ki, p)) = self.isolation
            && ki <= k
        {
            markers.push(Marker::fault_isolated(p));
        }
        let steering = d.steering.get(k).copied().unwrap_or(0.0) as f32;
        let vehicle = Vehicle::new(self.run[k], d.attitude[k], palette(0))
            .with_shape(shape(self.body, steering), self.size);
        let paths = vec![
            Polyline::reference(&self.reference[..]),
            Polyline::run(&self.run[..=k], 0),
        ];
        // The legend is the same in every frame: it names the markers still to come.
        let mut legend = vec![
            LegendEntry::path("reference", &paths[0]),
            LegendEntry::path("actual (true position)", &paths[1]),
        ];
        if let (Some((_, p)), Some(t)) = (self.onset, d.onset_t) {
            let label = format!("fault onset (t = {t:.1} s)");
            legend.push(LegendEntry::marker(label, &Marker::fault_onset(p)));
        }
        if let (Some((_, p)), Some(t)) = (self.isolation, d.isolation_t) {
            let label = format!("isolated {} (t = {t:.1} s)", d.isolated);
            legend.push(LegendEntry::marker(label, &Marker::fault_isolated(p)));
        }
        let mut scene = VehicleScene {
            vehicles: vec![vehicle],
            paths,
            markers,
            ..Default::default()
        };
        scene.grid.plane = self.plane;
        scene.light_dir = self.plane.light_dir();
        scene.annotations.legend = legend;
        scene
    }
}

/// The render shape of a body, with the car's front wheels at `steering_rad`.
fn shape(body: Body, steering_rad: f32) -> VehicleShape {
    match body {
        Body::Quadrotor => VehicleShape::Quadrotor,
        Body::Car => VehicleShape::Car { steering_rad },
        Body::DuctedFan => VehicleShape::DuctedFan,
    }
}

/// The final scene of the run.
fn render_final(r: &mut Renderer, data: &Records) -> Result<Image> {
    let d = SceneData::new(data)?;
    let last = d.rows() - 1;
    Ok(match d.tank_scene(&data.header, last) {
        Some(mut s) => {
            // The final picture shows the isolated component whenever there was a decision.
            if d.isolation_t.is_some() {
                s.highlight = d.highlight.clone();
            }
            r.render_tanks(&s)?
        }
        None => {
            let parts = VehicleParts::new(&d)?;
            r.render_vehicles(&parts.scene(&d, last))?
        }
    })
}

/// Video times of the frames: t_j = j·speed/fps, j = 0, 1, … while t_j ≤ `t_end_s`.
/// `speed` defaults to 1, or `t_end_s / 30` for runs longer than 30 s.
pub fn frame_times(t_end_s: f64, fps: u32, speed: Option<f64>) -> Vec<f64> {
    let speed = speed
        .filter(|s| s.is_finite() && *s > 0.0)
        .unwrap_or(if t_end_s > 30.0 { t_end_s / 30.0 } else { 1.0 });
    let step = speed / f64::from(fps.max(1));
    let n = (t_end_s.max(0.0) / step + 1e-9).floor() as usize;
    (0..=n).map(|j| j as f64 * step).collect()
}

fn remove_stale_frames(dir: &Path) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let name = name.to_string_lossy();
        let is_frame = name
            .strip_prefix("frame_")
            .and_then(|r| r.strip_suffix(".png"))
            .is_some_and(|n| n.len() == 6 && n.bytes().all(|b| b.is_ascii_digit()));
        if is_frame {
            std::fs::remove_file(e.path())
                .with_context(|| format!("removing old frame {}", e.path().display()))?;
        }
    }
    Ok(())
}

/// Writes `dir/frames/frame_000001.png …` at `args.fps` with one reused renderer; a
/// progress bar goes to stderr. Older `frame_NNNNNN.png` files there are removed first.
/// Labels and PNG encoding run on other threads while the next frames render.
pub fn write_frames(
    dir: &Path,
    data: &Records,
    args: &PictureArgs,
    renderer: &mut Renderer,
) -> Result<usize> {
    let d = SceneData::new(data)?;
    if d.rows() == 0 {
        return Ok(0);
    }
    let frames_dir = dir.join(FRAMES_DIR);
    std::fs::create_dir_all(&frames_dir)
        .with_context(|| format!("creating directory {}", frames_dir.display()))?;
    remove_stale_frames(&frames_dir)?;
    let t_end = d.t[d.rows() - 1];
    let times = frame_times(t_end, args.fps, args.speed);
    let bar = ProgressBar::new(times.len() as u64);
    if let Ok(style) = ProgressStyle::with_template(
        "{prefix} [{bar:40.cyan/blue}] {pos}/{len} frames, {per_sec}, eta {eta}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix("rendering");

    let vehicles = match d.scene {
        SceneSpec::Vehicle { .. } => Some(VehicleParts::new(&d)?),
        SceneSpec::Tanks(_) | SceneSpec::Columns => None,
    };
    // A fixed camera and grid for the whole sequence: framed on the full run.
    let (camera, grid_extent, legend_corner) = match &vehicles {
        Some(q) => {
            let full = q.scene(&d, d.rows() - 1);
            (
                Some(full.resolved_camera(renderer.size())),
                Some(full.grid_extent()),
                Some(full.resolved_legend_corner(renderer.size())),
            )
        }
        None => (None, None, None),
    };

    // Rendering, read-back and PNG encoding of successive frames overlap; one encoder
    // thread per core.
    let encoders = std::thread::available_parallelism().map_or(2, |n| n.get());
    let mut writer = renderer.frame_writer(encoders);
    let mut k = 0usize;
    let result = (|| -> Result<usize> {
        for (j, &tf) in times.iter().enumerate() {
            while k + 1 < d.rows() && d.t[k + 1] <= tf + 1e-9 {
                k += 1;
            }
            let path = frames_dir.join(format!("frame_{:06}.png", j + 1));
            match &vehicles {
                Some(q) => {
                    let mut s = q.scene(&d, k);
                    s.camera = camera;
                    s.grid.extent = grid_extent;
                    s.annotations.legend_corner = legend_corner;
                    writer.push_vehicles(&s, path)?;
                }
                None => match d.tank_scene(&data.header, k) {
                    Some(s) => writer.push_tanks(&s, path)?,
                    None => bail!("a vehicle scene without its parts"),
                },
            }
            bar.inc(1);
        }
        Ok(writer.finish()?)
    })();
    bar.finish_and_clear();
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_cover_the_run_at_the_requested_rate() {
        let t = frame_times(2.0, 30, None);
        assert_eq!(t.len(), 61);
        assert!((t[60] - 2.0).abs() < 1e-12);
        // Long runs are squeezed into 30 s of video.
        assert_eq!(frame_times(500.0, 30, None).len(), 901);
        assert_eq!(frame_times(500.0, 2, Some(100.0)).len(), 11);
    }
}
