"""Referee rules: :mod:`.common` holds the pieces every mission shares (clock, half-court exchange, resets,
message boxes, zone tests); :mod:`.water_polo` the water-polo referee (1v1, 3v3, 5v5). The other missions keep
their own rules in their module under :mod:`urwpg_jax.missions`, built from :mod:`.common`."""
