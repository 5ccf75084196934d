//! Pictures without a display: a small rasteriser, placement previews, candidate images and the gallery.
//!
//! Everything runs in-process and offline (no OpenGL, no OpenSCAD): [`scene`] turns a [`Scene`]
//! of meshes, arrows and markers into orthographic tiles ([`render_views`]) with our own
//! rasteriser ([`raster`]), 5x7 bitmap font ([`font`]) and decorations ([`overlay`]);
//! [`sheet`] builds contact sheets and [`html`] the self-contained `index.html` gallery a user
//! picks a design from.

pub mod camera;
pub mod detected;
pub mod font;
pub mod html;
pub mod image;
pub mod overlay;
pub mod primitives;
pub mod raster;
pub mod scene;
pub mod sheet;

pub use camera::{Camera, View};
pub use html::{write_index_html, CandidateCard, GalleryPage};
pub use image::{Image, Rgb};
pub use scene::{palette, render_view, render_views, views_size, Item, Scene};
pub use sheet::contact_sheet;

/// Why a picture or page could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PreviewError {
    /// Writing the file failed (exists without `--force`, or an I/O error).
    #[error(transparent)]
    Output(#[from] crate::fsout::OutputError),
    /// The pixel buffer does not match the stated size.
    #[error("image {width}x{height} has {bytes} bytes of pixels, expected 3 per pixel; build images with Image::new")]
    BadImage {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
        /// Bytes present.
        bytes: usize,
    },
    /// A PNG could not be decoded.
    #[error("not a readable PNG")]
    BadPng(#[source] png::DecodingError),
    /// A PNG decodes but in a colour type we do not read.
    #[error("not a readable PNG: unsupported colour type {0}")]
    PngColour(String),
    /// A gallery card refers to a file that is not there or not relative to the page.
    #[error("gallery card {card}: {what} {path:?} {why}; write the file into the gallery folder first and pass its path relative to it")]
    BadLink {
        /// The card id.
        card: String,
        /// What the link is (image, assembly, mesh).
        what: String,
        /// The link as given.
        path: String,
        /// What is wrong with it.
        why: String,
    },
}
