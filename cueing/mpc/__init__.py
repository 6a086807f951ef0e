"""Model-predictive cueing (``algorithm = "mpc"``): a host algorithm (``cueing.systems.HostAlgorithm``)
that predicts the cab with the plant's own servo and beam model and solves a QP per frame."""
