"""Representations learnt from the trajectories: the CPC encoder and its InfoNCE training (``cpc``),
the global-distance heads (``geodesic``), the frozen numpy copy the rewards run (``frozen``), and
the autoencoder baseline of §6.2 (``autoencoder``)."""
