"""Tools built on the harness: the demo, the speed benchmark, the expert check, golden
checksums, diagnostics, the gallery and result plots."""
