//! The one integration-test binary (linking egui, wgpu and clarabel once instead of once per
//! file): a module per area.

mod certify;
mod claims;
mod cli;
mod codegen;
mod gpu_map;
mod interval_properties;
mod layering;
mod paper_examples;
mod projection;
mod properties;
mod reference;
mod render;
mod robust;
mod simulator;
mod sweep;
mod synthesis;
mod ui;
mod vector_maps;
