//! Charts produce PNGs of the requested size with non-background content (no GPU needed).

use flatbed_render::{
    Image, Panel, ResidualChart, Series, Signature, SignatureTable, StateChart, palette,
    residual_chart, signature_table, state_chart,
};

fn non_white(img: &Image) -> usize {
    img.rgba
        .chunks_exact(4)
        .filter(|p| p[0] < 250 || p[1] < 250 || p[2] < 250)
        .count()
}

fn decode(path: &std::path::Path) -> (u32, u32, Vec<u8>) {
    let dec = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(path).expect("open"),
    ));
    let mut r = dec.read_info().expect("png header");
    let mut buf = vec![0; r.output_buffer_size().expect("size")];
    let info = r.next_frame(&mut buf).expect("png data");
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("flatbed-render-charts-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("tmp dir");
    d.join(name)
}

#[test]
fn residual_chart_png_has_requested_size_and_content() {
    let t: Vec<f64> = (0..500).map(|i| i as f64 * 0.02).collect();
    let r: Vec<f64> = t
        .iter()
        .map(|t| if *t > 5.0 { 2.0 } else { 0.2 * t.sin() })
        .collect();
    let mut c = ResidualChart::new(
        "residuals",
        &t,
        vec![
            Series::new("r1", r.clone(), palette(0)),
            Series::new("r2", r, palette(1)),
        ],
    );
    c.fault_onset = Some(5.0);
    c.detection = Some(5.3);
    let img = residual_chart(&c, (900, 500)).expect("chart");
    assert_eq!((img.width, img.height), (900, 500));
    assert!(non_white(&img) > 900 * 500 / 50, "chart is nearly empty");
    // The ±1 band is shaded green-ish somewhere.
    let greenish = img
        .rgba
        .chunks_exact(4)
        .filter(|p| p[1] > p[0] + 10 && p[1] > p[2] + 10)
        .count();
    assert!(
        greenish > 1000,
        "threshold band not visible ({greenish} px)"
    );
    let path = tmp("residuals.png");
    img.write_png(&path).expect("write");
    let (w, h, data) = decode(&path);
    assert_eq!((w, h), (900, 500));
    assert!(data.chunks_exact(4).any(|p| p[0] < 128));
}

#[test]
fn state_chart_has_requested_size_and_rejects_length_mismatch() {
    let t: Vec<f64> = (0..300).map(|i| i as f64 * 0.1).collect();
    let x: Vec<f64> = t.iter().map(|t| t.cos()).collect();
    let panel = Panel {
        title: "x".into(),
        y_label: "x [m]".into(),
        series: vec![
            Series::reference("ref", x.clone()),
            Series::new("run", x.iter().map(|v| v * 0.9).collect(), palette(0)),
        ],
    };
    let c = StateChart::new("states", &t, vec![panel.clone(), panel.clone()]);
    let img = state_chart(&c, (640, 480)).expect("chart");
    assert_eq!(
        (img.width, img.height, img.rgba.len()),
        (640, 480, 640 * 480 * 4)
    );
    assert!(non_white(&img) > 640 * 480 / 50);
    let mut bad = panel;
    bad.series[0].values.pop();
    assert!(state_chart(&StateChart::new("bad", &t, vec![bad]), (640, 480)).is_err());
}

#[test]
fn signature_table_colours_cells_by_value() {
    let t = SignatureTable {
        title: "signatures".into(),
        faults: vec!["f1".into(), "f2".into()],
        residuals: vec!["r1".into(), "r2".into(), "r3".into()],
        cells: vec![
            vec![Signature::One, Signature::Zero, Signature::Undetermined],
            vec![Signature::Zero, Signature::One, Signature::One],
        ],
        peaks: Some(vec![vec![2.0, 0.1, 0.5], vec![0.0, 1.5, 3.0]]),
    };
    let img = signature_table(&t, (800, 400)).expect("table");
    assert_eq!((img.width, img.height), (800, 400));
    let red = img
        .rgba
        .chunks_exact(4)
        .filter(|p| p[0] > 190 && p[1] < 70 && p[2] < 70)
        .count();
    assert!(red > 2000, "the '1' cells should be red ({red} px)");
    let mut wrong = t.clone();
    wrong.cells.pop();
    assert!(signature_table(&wrong, (800, 400)).is_err());
}
