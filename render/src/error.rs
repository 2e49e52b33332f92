use std::path::PathBuf;

/// Everything that can go wrong in `flatbed-render`.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No graphics adapter (GPU or CPU rasteriser) could be found.
    #[error(
        "no graphics adapter found ({reason}); install mesa-vulkan-drivers + libvulkan1 \
         (CPU rasteriser lavapipe), or set WGPU_BACKEND=gl to use EGL/llvmpipe"
    )]
    NoAdapter {
        /// What wgpu reported.
        reason: String,
    },
    /// The adapter was found but refused to create a device.
    #[error("could not create a wgpu device: {0}")]
    Device(String),
    /// The requested image size is zero or larger than the device allows.
    #[error("invalid render size {width}×{height} (each side must be 1..={max})")]
    InvalidSize {
        /// Requested width in pixels.
        width: u32,
        /// Requested height in pixels.
        height: u32,
        /// Largest side the device supports.
        max: u32,
    },
    /// Mapping the read-back buffer or waiting for the GPU failed.
    #[error("reading the frame back from the GPU failed: {0}")]
    Readback(String),
    /// Writing a file failed.
    #[error("could not write {path}: {source}")]
    Io {
        /// The file that was being written.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Png(String),
    /// Drawing a chart failed (plotters).
    #[error("chart drawing failed: {0}")]
    Chart(String),
    /// The input data is inconsistent (e.g. series length differs from the time axis).
    #[error("invalid input: {0}")]
    InvalidInput(String),
}

/// Result alias for this crate.
pub type Result<T, E = RenderError> = std::result::Result<T, E>;
