//! Writes example charts to PNG: `cargo run -p flatbed-render --example charts [OUT_DIR]`.

use std::path::PathBuf;

use flatbed_render::{
    Color, Panel, ResidualChart, Series, Signature, SignatureTable, StateChart, palette,
    residual_chart, signature_table, state_chart,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "out".into()));
    std::fs::create_dir_all(&out)?;
    let time: Vec<f64> = (0..2001).map(|i| i as f64 * 0.01).collect();
    let (t_fault, t_det) = (8.0, 8.6);
    let noise = |i: usize, k: f64| ((i as f64 * 12.9898 + k).sin() * 43758.5453).fract() - 0.5;
    let residual = |k: f64, gain: f64| -> Vec<f64> {
        time.iter()
            .enumerate()
            .map(|(i, &t)| {
                let f = if t > t_fault {
                    gain * (1.0 - (-(t - t_fault) / 0.4).exp())
                } else {
                    0.0
                };
                0.5 * noise(i, k) + f
            })
            .collect()
    };
    let mut chart = ResidualChart::new(
        "Normalised residuals, actuator fault on rotor 2",
        &time,
        vec![
            Series::new("r1x_alpha", residual(1.0, 2.5), palette(0)),
            Series::new("r2y_alpha", residual(2.0, 0.0), palette(0)),
            Series::new("r3z", residual(3.0, -3.2), palette(0)),
        ],
    );
    chart.fault_onset = Some(t_fault);
    chart.detection = Some(t_det);
    residual_chart(&chart, (1280, 720))?.write_png(out.join("residuals.png"))?;

    let reference: Vec<f64> = time.iter().map(|t| (0.3 * t).sin()).collect();
    let without: Vec<f64> = time
        .iter()
        .zip(&reference)
        .map(|(t, r)| {
            if *t > t_fault {
                r + 0.4 * (t - t_fault)
            } else {
                *r
            }
        })
        .collect();
    let with: Vec<f64> = time
        .iter()
        .zip(&reference)
        .map(|(t, r)| {
            if *t > t_fault {
                r + 0.3 * (t - t_fault) * (-(t - t_fault)).exp()
            } else {
                *r
            }
        })
        .collect();
    let panel = |title: &str, y: &str, s: f64| Panel {
        title: title.into(),
        y_label: y.into(),
        series: vec![
            Series::reference("reference", reference.iter().map(|v| v * s).collect()),
            Series::new(
                "without reconfiguration",
                without.iter().map(|v| v * s).collect(),
                palette(1),
            ),
            Series::new(
                "with reconfiguration",
                with.iter().map(|v| v * s).collect(),
                palette(0),
            ),
        ],
    };
    let mut states = StateChart::new(
        "Position against reference",
        &time,
        vec![
            panel("x", "x [m]", 2.0),
            panel("y", "y [m]", 1.0),
            panel("z", "z [m]", 0.5),
        ],
    );
    states.fault_onset = Some(t_fault);
    states.detection = Some(t_det);
    state_chart(&states, (1280, 720))?.write_png(out.join("states.png"))?;

    use Signature::{One as I, Undetermined as U, Zero as O};
    let table = SignatureTable {
        title: "Fault signatures".into(),
        faults: ["rotor 1", "rotor 2", "rotor 3", "rotor 4", "IMU gyro"]
            .map(String::from)
            .to_vec(),
        residuals: ["r1", "r2", "r3", "r4"].map(String::from).to_vec(),
        cells: vec![
            vec![I, O, I, O],
            vec![O, I, I, O],
            vec![I, O, O, I],
            vec![O, I, O, I],
            vec![U, U, I, I],
        ],
        peaks: Some(vec![
            vec![3.1, 0.2, 2.4, 0.4],
            vec![0.3, 2.9, 1.8, 0.1],
            vec![2.2, 0.6, 0.3, 3.5],
            vec![0.1, 1.9, 0.2, 2.7],
            vec![0.9, 0.7, 1.4, 1.2],
        ]),
    };
    signature_table(&table, (1280, 720))?.write_png(out.join("signatures.png"))?;
    let _ = Color::BLACK;
    println!("wrote {}", out.display());
    Ok(())
}
