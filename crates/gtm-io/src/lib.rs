//! Scene files (RON), particle CSV, results (CSV/JSON), VTK files for ParaView, PNG plots; atomic writes.
