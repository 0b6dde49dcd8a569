"""armocap: optical motion capture fused with discrete mechanics and optimal control (DMOCC).

Reproduces Gail et al., "Towards bridging the gap between motion capturing and biomechanical
optimal control simulations" (three-body arm, director coordinates, discrete null space method).

Layers, each importing only the ones before it:
readers/writers -> cleaning, sta -> model, personalise -> mechanics, simulate, ik -> ocp -> metrics -> figures.
"""

__version__ = "0.1.0"

MODEL_MARKERS: tuple[str, ...] = ("el_in", "el_out", "el_tip", "wr_th", "wr_pi", "hand")
"""The six modelled markers of the paper (Fig. 2), in this order everywhere."""

__all__ = ["MODEL_MARKERS", "__version__"]
