"""Analysis of simulated (and measured) beats: Fourier modes, fit quality, summaries."""

from .modes import (FundamentalMode, fundamental_mode, phase_drop, r_squared, tip_amplitude,
                    wave_direction)
from .summary import limit_cycle, summarize

__all__ = ["FundamentalMode", "fundamental_mode", "r_squared", "wave_direction",
           "tip_amplitude", "phase_drop", "summarize", "limit_cycle"]
