"""Signal toolbox: spectra, band levels, vibration levels, filters and model–data metrics.

Pure functions in the style of :mod:`scipy.signal` (``x, fs, axis=-1``; frequency first).
Definitions of every metric: ``docs/signals.md``.
"""
# The names below are loaded on first use (PEP 562): importing one submodule, e.g.
# ``solvers.signals.display`` for the API's plot decimation, must not pull in scipy.signal
# (~1.5–3.5 s of import, most of a service's start-up) through this package's __init__.
_SUBMODULE_OF = {
    **dict.fromkeys(("KB_CORNER_HZ", "apply_kb", "bandpass", "highpass", "integrate_acceleration",
                     "kb_weighting", "lowpass", "resample_to_sensor"), "filters"),
    **dict.fromkeys(("REF_ACCELERATION_ISO", "REF_VELOCITY_FTA", "REF_VELOCITY_ISO", "TAU_FAST", "TAU_SLOW",
                     "ppv", "running_rms", "velocity_level"), "levels"),
    **dict.fromkeys(("G_STANDARD", "align", "calibration_criteria", "criteria_table", "db_ratio",
                     "level_differences_db", "rmsd"), "metrics"),
    **dict.fromkeys(("amplitude_spectrum", "coherence", "third_octave_bands", "third_octave_levels",
                     "welch_psd"), "spectral"),
    **dict.fromkeys(("WEIGHTINGS", "apply_weighting", "weighting_db", "weighting_magnitude",
                     "weighting_response"), "weighting"),
}


def __getattr__(name: str):
    mod = _SUBMODULE_OF.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib
    value = getattr(importlib.import_module(f"{__name__}.{mod}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_SUBMODULE_OF))


__all__ = [
    "G_STANDARD", "KB_CORNER_HZ", "REF_ACCELERATION_ISO", "REF_VELOCITY_FTA", "REF_VELOCITY_ISO",
    "TAU_FAST", "TAU_SLOW", "WEIGHTINGS",
    "align", "amplitude_spectrum", "apply_kb", "bandpass", "calibration_criteria", "coherence",
    "criteria_table", "db_ratio", "highpass", "integrate_acceleration", "kb_weighting",
    "level_differences_db", "lowpass", "ppv", "resample_to_sensor", "rmsd", "running_rms",
    "third_octave_bands", "third_octave_levels", "velocity_level", "weighting_db",
    "weighting_magnitude", "weighting_response", "apply_weighting", "welch_psd",
]
