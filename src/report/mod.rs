//! What people look at: HTML pages and the plots and map figures in them.

pub mod html;
pub mod map_figures;
pub mod plot;
pub mod viewer;
