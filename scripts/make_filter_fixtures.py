#!/usr/bin/env python3
"""Reference vectors for the Butterworth forward-backward filter (scipy sosfiltfilt).

Writes crates/estimate/tests/fixtures/sosfiltfilt_<name>.f64: little-endian float64 outputs.
The inputs are made by formulas that crates/estimate/tests/filter_reference.rs repeats exactly
(integer LCG noise, so both languages produce the same numbers). Needs numpy and scipy:
    pip install numpy scipy && python3 scripts/make_filter_fixtures.py
"""
import pathlib
import numpy as np
from scipy import signal

OUT = pathlib.Path(__file__).resolve().parent.parent / "crates/estimate/tests/fixtures"


def lcg_noise(n, seed):
    """Uniform noise in [-1, 1) from a 64-bit LCG (Knuth's MMIX constants)."""
    out = np.empty(n)
    s = seed
    for i in range(n):
        s = (6364136223846793005 * s + 1442695040888963407) % (1 << 64)
        out[i] = (s >> 11) / float(1 << 53) * 2.0 - 1.0
    return out


def hopping(n, fs):
    t = np.arange(n) / fs
    x = 1822.0 * np.maximum(0.0, np.sin(2 * np.pi * 2.5 * t)) ** 1.5
    return x + 5.0 * lcg_noise(n, 7)


def chirp_step(n, fs):
    t = np.arange(n) / fs
    x = np.where(t > 7.3, 1.0, 0.0) + 0.3 * np.sin(2 * np.pi * (0.5 + 2.0 * t) * t)
    return x + 0.01 * lcg_noise(n, 11)


CASES = {
    "hopping_o5_25hz_1000_odd": (hopping, 30000, 1000.0, 5, 25.0, "odd"),
    "chirp_o5_25hz_1000_odd": (chirp_step, 30000, 1000.0, 5, 25.0, "odd"),
    "chirp_o4_10hz_200_even": (chirp_step, 6000, 200.0, 4, 10.0, "even"),
}

if __name__ == "__main__":
    OUT.mkdir(parents=True, exist_ok=True)
    for name, (make, n, fs, order, fc, pad) in CASES.items():
        x = make(n, fs)
        sos = signal.butter(order, fc, fs=fs, output="sos")
        y = signal.sosfiltfilt(sos, x, padtype=pad)
        y.astype("<f8").tofile(OUT / f"sosfiltfilt_{name}.f64")
        print(name, n, float(np.abs(y).max()))
