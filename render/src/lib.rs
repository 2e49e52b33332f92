//! Pictures for flatbed: headless wgpu scenes to PNG and plotters charts, from plain data.
//!
//! ```no_run
//! use flatbed_render::{
//!     Color, LegendEntry, Marker, Polyline, VehicleScene, RenderSize, Renderer, Vehicle,
//! };
//! use flatbed_render::glam::{Quat, Vec3};
//!
//! let mut renderer = Renderer::new(RenderSize::HD)?; // device + pipelines, once
//! let reference: Vec<Vec3> = (0..200).map(|i| Vec3::new(0.05 * i as f32, 0.0, 1.0)).collect();
//! let mut scene = VehicleScene {
//!     vehicles: vec![Vehicle::new(Vec3::new(10.0, 0.0, 1.0), Quat::IDENTITY, Color::srgb(31, 119, 180))],
//!     paths: vec![Polyline::reference(&reference[..])],
//!     markers: vec![Marker::fault_onset(Vec3::new(5.0, 0.0, 1.0))],
//!     ..Default::default()
//! };
//! // Axis labels in metres are on by default; the legend names what the caller drew.
//! scene.annotations.legend = vec![
//!     LegendEntry::path("reference", &scene.paths[0]),
//!     LegendEntry::marker("fault onset", &scene.markers[0]),
//! ];
//! renderer.render_vehicles(&scene)?.write_png("out/quad.png")?;
//! # Ok::<(), flatbed_render::RenderError>(())
//! ```
//!
//! # Frames and units
//! * World frame: **x forward, y left, z up**, metres; the ground is the plane z = 0.
//! * Vehicle attitude: `world_from_body` quaternion (body x forward, y left, z up). A
//!   [`Vehicle`] is drawn as a quadrotor, a car or a planar ducted fan ([`VehicleShape`]).
//! * [`Color`] is **linear** RGBA in 0..=1; build it from sRGB bytes with [`Color::srgb`].
//!   Images are 8-bit **sRGB** RGBA, rows from the top.
//! * Line widths and marker sizes are in **pixels**; everything else in metres.
//! * Tank levels are metres of water above the tank floor.
//!
//! # Text
//! [`Annotations`] (a legend and scale labels in metres, in each scene) are drawn on the
//! CPU onto the read-back image, and the charts' text likewise, both in DejaVu Sans shipped
//! with the crate (`render/assets/fonts/`): no system fonts, fontconfig or freetype.
//!
//! # Cost
//! [`Renderer::new`] creates the device, pipelines and targets once (≈0.3 s); every
//! `render_*` call reuses them, the instance buffers and the read-back buffers, so rendering
//! many frames of a scene with a moving vehicle and growing paths only uploads the
//! per-frame instances. Dense paths are simplified in screen space (skipped points stay
//! within 0.3 px of the drawn segments) before upload. For frame sequences,
//! [`Renderer::frame_writer`] overlaps the read-back of one frame with the rendering of the
//! next and draws labels and encodes PNGs on other threads (`cargo bench -p flatbed-render
//! --bench frames`: about 125-155 frames/s at 1280×720 on two loaded cores with lavapipe).
//!
//! Lines, grid, dashes and markers get analytic anti-aliasing in the fragment shaders
//! (coverage from the distance to the line), so the default of 1 sample per pixel already
//! draws them with clean edges. On the CPU rasteriser (lavapipe) 4× MSAA costs 3-4× the
//! frame time; [`Renderer::with_samples`] with 4 samples also smooths mesh silhouettes
//! (vehicles, tanks). The colour target stores sRGB-encoded values written by the shaders
//! (shading is in linear light; blending and MSAA resolve act on the encoded values).

mod annotations;
mod camera;
mod chart_backend;
mod charts;
mod color;
mod error;
mod font;
mod frames;
mod image;
mod mesh;
mod overlay;
mod renderer;
mod tanks;
mod text;
mod vehicles;

pub use annotations::{Annotations, Corner, LegendEntry, LegendKey};
pub use camera::{Bounds, Camera, FRAMING_AZIMUTH_DEG, FRAMING_ELEVATION_DEG, Projection};
pub use charts::{
    Heatmap, HeatmapPanel, Panel, ResidualChart, Series, SeriesStyle, Signature, SignatureTable,
    StateChart, heatmap, residual_chart, signature_table, state_chart,
};
pub use color::{Color, palette};
pub use error::{RenderError, Result};
pub use frames::FrameWriter;
pub use image::Image;
pub use renderer::{RenderSize, Renderer, SAMPLE_COUNT};
pub use tanks::{Pump, Tank, TankComponent, TankGeometry, TankScene};
pub use vehicles::{
    Grid, GridExtent, GridPlane, LineStyle, Marker, MarkerShape, Polyline, Vehicle, VehicleScene,
    VehicleShape, WALL_AZIMUTH_DEG, WALL_ELEVATION_DEG,
};

/// The glam version used in the public API (positions, rotations).
pub use glam;
