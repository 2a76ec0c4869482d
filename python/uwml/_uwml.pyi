# Type stubs of the private extension module, checked by `python -m mypy.stubtest uwml._uwml`.
__version__: str
