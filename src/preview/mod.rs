//! Pictures without a display: a small rasteriser, placement previews, candidate images and the gallery.
