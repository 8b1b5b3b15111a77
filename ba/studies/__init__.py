"""What one does with adjustments: synthetic blocks with their truth (``synth``), the
comparison of rotation parameterisations and its Monte Carlo studies (``compare``), the
benchmarks against pycolmap (``benchmark``), and the agreement of ``ba``'s solutions with
pycolmap's on the same reconstruction (``agreement``)."""
