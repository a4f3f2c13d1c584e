"""What the results say: the latent geometry against the true distances (``geometry``), interval
statistics over seeds (``statistics``), per-env summaries (``summary``), the texture probe of §6.2."""
