"""helicoid's reference hexapod simulator (MuJoCo): see sim/README.md."""
