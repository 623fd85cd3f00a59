"""hexresponse: response of a hexagonal granular packing in the uniform force ensemble."""
__version__ = "0.1.0"
