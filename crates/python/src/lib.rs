//! pbbot for Python (the `pbbot._native` module): the game as Gymnasium envs stepped in Rust
//! without Python in between, and the bot as a library. The Python package around it
//! (`python/pbbot/__init__.py`) declares the spaces, does Gymnasium's seeding and registers
//! `pbbot/FlappyBird-v0`.

use pyo3::prelude::*;

mod bot;
mod env;
mod error;
mod obs;
mod vector;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<env::Game>()?;
    m.add_class::<vector::VecGame>()?;
    m.add_class::<bot::NativeBot>()?;
    m.add("ModelFileError", m.py().get_type::<error::ModelFileError>())?;
    m.add("POSITIONS_LEN", obs::POSITIONS_LEN)?;
    m.add("FEATURES_LEN", a3c::features::FEATURES_LEN)?;
    m.add("MAX_PIPES", flappy::MAX_PIPES)?;
    m.add("FRAME_SIDE", flappy::render::SIDE)?;
    m.add("FRAME_STACK", flappy::render::STACK)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
