"""The symbolic model (sympy), at its old name: :mod:`ppp_pin.model.symbolic` (the one
derivation of every robot, the PPP included) and :mod:`ppp_pin.model.notation` (how it is
written). Loaded on demand: it imports sympy."""

from ppp_pin.model.notation import readable, to_text, unicode_text
from ppp_pin.model.symbolic import (
                                    CHAIN_STAGES,
                                    MAX_SYMBOLIC_JOINTS,
                                    NO_FORK,
                                    STAGE_TITLES,
                                    ChainModel,
                                    chain_derivation,
                                    christoffel_symbols,
                                    coriolis_from_christoffel,
                                    derive,
                                    derive_chain,
                                    symbolic_skip_reason,  # fmt: skip
)

#: The model :func:`derive` returns (the name of the PPP's model before one derivation).
SymbolicModel = ChainModel

__all__ = ["CHAIN_STAGES", "MAX_SYMBOLIC_JOINTS", "NO_FORK", "STAGE_TITLES", "ChainModel",
           "SymbolicModel", "chain_derivation", "christoffel_symbols",
           "coriolis_from_christoffel", "derive", "derive_chain", "readable",
           "symbolic_skip_reason", "to_text", "unicode_text"]  # fmt: skip
