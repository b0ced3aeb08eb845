//! The rain/runoff particle system and progressive lakes on a terrain, writing by-reference geometry — not built yet.
