"""Study package: parameters, scenarios, metrics and figures of the I-AUV cooperation study."""
from study.parameters import ParameterError, Parameters, load_parameters

__all__ = ["ParameterError", "Parameters", "load_parameters"]
