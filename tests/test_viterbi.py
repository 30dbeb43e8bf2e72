import itertools

import numpy as np

from humanimation.lift.viterbi import viterbi2


def test_matches_brute_force():
    rng = np.random.default_rng(0)
    for _ in range(15):
        N, K = 6, 3
        X = rng.normal(size=(N, K, 2))
        U = rng.random((N, K))
        wa, wv = rng.random(), rng.random()
        best = min(
            (U[np.arange(N), p].sum()
             + wa * ((X[np.arange(N), p][2:] - 2 * X[np.arange(N), p][1:-1] + X[np.arange(N), p][:-2]) ** 2).sum()
             + wv * ((X[np.arange(N), p][1:] - X[np.arange(N), p][:-1]) ** 2).sum(), p)
            for p in itertools.product(range(K), repeat=N))
        choice, cost = viterbi2(X, U, w_acc=wa, w_vel=wv)
        assert np.isclose(cost, best[0]) and tuple(choice) == best[1]


def test_passes_through_a_tangent_point():
    # depth offset x = t - 5 crosses zero; the two candidates are +|x| and -|x|.
    # Nearest-previous cannot tell them apart at the crossing; acceleration can.
    x = np.arange(20.0) - 5
    X = np.stack([np.abs(x), -np.abs(x)], axis=1)[..., None]
    choice, _ = viterbi2(X, np.zeros((20, 2)), w_acc=1.0)
    path = X[np.arange(20), choice, 0]
    assert np.allclose(path, x) or np.allclose(path, -x)


def test_batch_forced_and_missing():
    X = np.zeros((2, 5, 2, 1))
    X[:, :, 1] = 1.0
    X[1, 2] = np.nan          # frame without information
    U = np.zeros((2, 5, 2))
    U[:, :, 1] = 0.1
    forced = np.full((2, 5), -1)
    forced[0, 3] = 1
    choice, cost = viterbi2(X, U, w_acc=0.0, forced=forced)
    assert choice.shape == (2, 5) and choice[0, 3] == 1 and choice[1].tolist() in ([0, 0, 0, 0, 0], [0, 0, 1, 0, 0])
    assert np.isclose(cost[0], 0.1)


def test_velocity_on_its_own_state_and_per_transition_weights_match_brute_force():
    rng = np.random.default_rng(1)
    for _ in range(10):
        N, K = 6, 3
        X = rng.normal(size=(N, K, 2))
        Xv = rng.normal(size=(N, K, 3))
        U = rng.random((N, K))
        wa = rng.random()
        wv = rng.random(N - 1) * (rng.random(N - 1) > 0.4)          # some transitions free

        def total(p):
            P, Q = X[np.arange(N), p], Xv[np.arange(N), p]
            return (U[np.arange(N), p].sum() + wa * ((P[2:] - 2 * P[1:-1] + P[:-2]) ** 2).sum()
                    + (wv * ((Q[1:] - Q[:-1]) ** 2).sum(axis=1)).sum())
        best = min((total(p), p) for p in itertools.product(range(K), repeat=N))
        choice, cost = viterbi2(X, U, w_acc=wa, w_vel=wv, X_vel=Xv)
        assert np.isclose(cost, best[0]) and tuple(choice) == best[1]
        # batched: the same problem twice gives the same answer
        chb, costb = viterbi2(np.stack([X, X]), np.stack([U, U]), w_acc=wa, w_vel=np.stack([wv, wv]),
                              X_vel=np.stack([Xv, Xv]))
        assert np.allclose(costb, best[0]) and tuple(chb[1]) == best[1]
