"""API names ↔ Python names: ``shot.acquire`` → ``shot_acquire``; a param that is a Python
keyword (``lambda`` of shot.acquire) is passed as ``lambda_``."""

import keyword
import re

_CAMEL = re.compile(r"(?<=[a-z0-9])(?=[A-Z])")


def python_name(api_name: str) -> str:
    """``shot.acquire`` → ``shot_acquire``; ``rpc.discover`` → ``rpc_discover``."""
    name = _CAMEL.sub("_", api_name).lower()
    name = re.sub(r"[^0-9a-z_]", "_", name)
    if name[:1].isdigit() or keyword.iskeyword(name):
        name += "_"
    return name


def param_python_name(api_param: str) -> str:
    return api_param + "_" if keyword.iskeyword(api_param) else api_param


def param_api_name(python_param: str) -> str:
    """``lambda_`` → ``lambda``; every other name as it is."""
    if python_param.endswith("_") and keyword.iskeyword(python_param[:-1]):
        return python_param[:-1]
    return python_param
