#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Prints the coefficients of sdk/src/skeleton/fast_trig.hpp (lowest degree first) and each fit's
error: Chebyshev fits (mpmath.chebyfit, 40 digits) of
  atan(sqrt(u)) / sqrt(u) on [0, tan^2(pi/8)], 11 terms,
  sin(sqrt(u)) / sqrt(u) and cos(sqrt(u)) on [0, (pi/4)^2], 7 terms each.
Needs python3-mpmath. tests/skeleton/fast_trig_test.cpp checks the resulting functions."""
import mpmath as mp

mp.mp.dps = 40
TAN_PI_8 = mp.tan(mp.pi / 8)
PI_4 = mp.pi / 4
FITS = (
    ("atan", lambda u: mp.mpf(1) if u == 0 else mp.atan(mp.sqrt(u)) / mp.sqrt(u), TAN_PI_8**2, 11),
    ("sin", lambda u: mp.mpf(1) if u == 0 else mp.sin(mp.sqrt(u)) / mp.sqrt(u), PI_4**2, 7),
    ("cos", lambda u: mp.cos(mp.sqrt(u)), PI_4**2, 7),
)
for name, f, hi, terms in FITS:
    poly, err = mp.chebyfit(f, [0, hi], terms, error=True)
    print(f"{name}: fit error {mp.nstr(err, 3)}")
    for c in reversed(poly):
        print(f"  {float(c).hex()}  // {mp.nstr(c, 20)}")
