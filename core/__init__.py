"""The ground floor of surrogate-cal: errors (`core.errors`), the validation kit
(`core.validation`: field types, error messages, strict YAML reading) and the figure plumbing
(`core.figures`: headless matplotlib, PNG files), shared by the engine
(`dem`), the virtual lab tests (`experiments`) and the calibration layer (`surrogate_cal`).

It imports none of them, nor numba: the surrogates, designs and search can be used without the
engine.
"""
