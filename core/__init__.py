"""The ground floor of surrogate-cal: errors (`core.errors`) and the validation kit
(`core.validation`: field types, error messages, strict YAML reading), shared by the engine
(`dem`), the virtual lab tests (`experiments`) and the calibration layer (`surrogate_cal`).

It imports none of them, nor numba: the surrogates, designs and search can be used without the
engine.
"""
