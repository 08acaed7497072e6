"""``python -m sat_model SPACECRAFT.toml OUT.xml [--count N] ...``: write a viewable MJCF file."""

from sat_model.mjcf import main

raise SystemExit(main())
