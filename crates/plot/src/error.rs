//! The one error type of the crate.

/// One of the two pictures drawn for every figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// The raster picture (PNG).
    Png,
    /// The vector picture (SVG).
    Svg,
}

impl Format {
    /// The usual file extension, without the dot: `"png"` or `"svg"`.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}

impl std::fmt::Display for Format {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Format::Png => "PNG",
            Format::Svg => "SVG",
        })
    }
}

/// What went wrong while drawing a figure.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PlotError {
    /// The description of the figure is inconsistent (bad input, not a drawing failure),
    /// for example a series with more `x` than `y` values.
    #[error("invalid figure: {message}")]
    InvalidInput {
        /// What is wrong, naming the offending panel, series or path.
        message: String,
    },
    /// The plotting library or the PNG encoder failed while drawing.
    #[error("cannot draw the {format}: {message}")]
    Draw {
        /// The picture that failed.
        format: Format,
        /// The error reported by the plotting library or the encoder.
        message: String,
    },
    /// The bundled font could not be loaded.
    #[error("cannot load the bundled font: {message}")]
    Font {
        /// What went wrong.
        message: String,
    },
}

impl PlotError {
    pub(crate) fn invalid(message: impl Into<String>) -> Self {
        Self::InvalidInput {
            message: message.into(),
        }
    }

    pub(crate) fn draw(format: Format, message: impl std::fmt::Display) -> Self {
        Self::Draw {
            format,
            message: message.to_string(),
        }
    }
}
