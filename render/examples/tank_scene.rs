//! Renders three-tank scenes and a row of four vessels to PNG: `cargo run -p flatbed-render --example tank_scene [OUT_DIR]`.

use std::path::PathBuf;

use flatbed_render::{LegendEntry, Pump, RenderSize, Renderer, Tank, TankComponent, TankScene};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "out".into()));
    std::fs::create_dir_all(&out)?;
    let mut renderer = match Renderer::new(RenderSize::HD) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let mut scene = TankScene::three_tank([0.50, 0.30, 0.40]);
    for t in &mut scene.tanks {
        t.reference = Some(t.level);
    }
    scene.annotations.legend = vec![
        LegendEntry::patch("water (true level)", scene.water),
        LegendEntry::line("reference level", scene.reference_color, 4.0, false),
    ];
    renderer
        .render_tanks(&scene)?
        .write_png(out.join("tanks.png"))?;
    // Left to right: tanks 1, 3, 2.
    for (t, level) in scene.tanks.iter_mut().zip([0.46, 0.38, 0.33]) {
        *t = Tank {
            reference: t.reference,
            ..Tank::new(t.name.clone(), level)
        };
    }
    scene.highlight = vec![TankComponent::LevelSensor(1)];
    scene.annotations.legend.push(LegendEntry::patch(
        "isolated Fx3 (t = 400.0 s)",
        scene.highlight_color,
    ));
    renderer
        .render_tanks(&scene)?
        .write_png(out.join("tanks_sensor_fault.png"))?;
    scene.highlight = vec![TankComponent::Pump(1)];
    renderer
        .render_tanks(&scene)?
        .write_png(out.join("tanks_pump_fault.png"))?;
    // Any row of vessels: four, the pumps into the outer ones and into an inner one.
    let four = TankScene {
        tanks: [0.12, 0.48, 0.3, 0.2]
            .iter()
            .enumerate()
            .map(|(i, &level)| Tank::new(format!("tank {}", i + 1), level).with_reference(level))
            .collect(),
        pumps: [0, 2, 3].map(|feeds| Pump { feeds }).to_vec(),
        highlight: vec![TankComponent::Pump(1)],
        ..Default::default()
    };
    renderer
        .render_tanks(&four)?
        .write_png(out.join("vessels_four.png"))?;
    println!("wrote {}", out.display());
    Ok(())
}
