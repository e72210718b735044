"""Forward (LWLR) and inverse (L-BFGS-B, nearest neighbour) models of the paper section IV-A."""
