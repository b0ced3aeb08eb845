//! Height maps and what is computed on them: fractal generation, height-map I/O, grey-scale morphology, watershed,
//! depressions and terrain following, plus turning a map into a `Shape3D` — not built yet (issue 6).
