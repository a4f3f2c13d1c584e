import math

import numpy as np
import pytest
import torch
from conftest import shipped

from pcrl.config import CpcConfig
from pcrl.data.trajectories import read_parquet
from pcrl.errors import DataError, TrainingError
from pcrl.representation.cpc import (
    CPC,
    batches,
    embed,
    gather_windows,
    info_nce,
    load_cpc,
    save_cpc,
    train_cpc,
    window_starts,
)


def _embeddings(b=16, k=3, e=8, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.nn.functional.normalize(torch.randn(b, k, e, generator=g), dim=-1)


def test_perfect_predictor_beats_random_one():
    z = _embeddings()
    valid = torch.ones(16, 3, dtype=torch.bool)
    perfect, acc_perfect = info_nce(z, 10 * z, valid)
    random, _ = info_nce(z, _embeddings(seed=1), valid)
    assert perfect < random
    assert perfect < 0.1 and acc_perfect.tolist() == [1.0, 1.0, 1.0]
    # an uninformed predictor scores chance: log(B)
    uniform, _ = info_nce(z, torch.zeros_like(z), valid)
    assert uniform.item() == pytest.approx(math.log(16), rel=1e-5)


def _some_invalid(b=16, k=3, seed=0) -> torch.Tensor:
    """A ``(B, K)`` validity mask like an episode end gives: later steps of some windows masked."""
    valid = torch.ones(b, k, dtype=torch.bool)
    valid[5:9, 2] = False
    valid[11:13, 1:] = False
    valid[0, 2] = False
    return valid


def _noisy_predictions(z: torch.Tensor, noise: float = 0.9, seed: int = 2) -> torch.Tensor:
    """Predictions that pick the positive some of the time: accuracy strictly between 0 and 1."""
    return 5 * torch.nn.functional.normalize(z + noise * _embeddings(*z.shape, seed=seed), dim=-1)


def reference_info_nce(z: torch.Tensor, pred: torch.Tensor, valid: torch.Tensor) -> tuple[float, list[float]]:
    """InfoNCE written out with ``cross_entropy``: per k, only the valid windows, as both the rows
    scored and the candidate columns; the loss is the mean over all valid (window, k) pairs."""
    total, accuracy = 0.0, []
    for k in range(z.shape[1]):
        keep = torch.nonzero(valid[:, k]).squeeze(1)
        logits = pred[keep, k] @ z[keep, k].T  # (V, V): row i against the valid candidates
        target = torch.arange(len(keep))
        total += torch.nn.functional.cross_entropy(logits, target, reduction="sum").item()
        accuracy.append((logits.argmax(dim=1) == target).float().mean().item())
    return total / valid.sum().item(), accuracy


def test_info_nce_is_cross_entropy_on_the_valid_sub_matrix():
    z = _embeddings()
    pred, valid = _noisy_predictions(z), _some_invalid()
    loss, acc = info_nce(z, pred, valid)
    expected_loss, expected_acc = reference_info_nce(z, pred, valid)
    assert loss.item() == pytest.approx(expected_loss, rel=1e-5)
    assert acc.tolist() == pytest.approx(expected_acc)
    assert min(expected_acc) > 0 and max(expected_acc) < 1  # accuracy is informative here, not saturated


def test_masked_entries_are_neither_positives_nor_negatives():
    """Garbage in the masked slots of the predictions (rows) and of the targets (candidates) changes
    nothing: neither side of a masked entry is ever scored."""
    z = _embeddings()
    pred, valid = _noisy_predictions(z), _some_invalid()
    loss, acc = info_nce(z, pred, valid)
    g = torch.Generator().manual_seed(9)
    for side in ("predicted", "targets", "both"):
        garbage_z, garbage_pred = z.clone(), pred.clone()
        if side in ("targets", "both"):
            garbage_z[~valid] = 1e3 * torch.randn(int((~valid).sum()), z.shape[2], generator=g)
        if side in ("predicted", "both"):
            garbage_pred[~valid] = 1e3 * torch.randn(int((~valid).sum()), z.shape[2], generator=g)
        loss2, acc2 = info_nce(garbage_z, garbage_pred, valid)
        assert loss2.item() == pytest.approx(loss.item(), rel=1e-6), side
        assert torch.equal(acc, acc2), side


def test_context_never_sees_the_future_steps():
    """The context (GRU over the first ``context_length`` steps) and so every prediction W_k c_t
    ignore the future steps; each target z_{t+k} depends on step t+k alone."""
    cfg = shipped(CpcConfig, hidden_dim=16, embedding_dim=8, context_dim=12, context_length=4, predict_length=3)
    torch.manual_seed(0)
    model = CPC((5,), cfg).eval()
    contexts = []
    model.gru.register_forward_hook(lambda module, inputs, output: contexts.append(output[1][-1].detach()))
    windows = torch.randn(6, 7, 5)
    with torch.no_grad():
        z_future, predicted = model(windows)
        future = windows.clone()
        future[:, 4:] += 3 * torch.randn(6, 3, 5)  # every future step t+1..t+3
        z_changed, predicted_future = model(future)
        one = windows.clone()
        one[:, 5] += 3 * torch.randn(6, 5)  # step t+2 (k = 2) only
        z_one, _ = model(one)
        earlier = windows.clone()
        earlier[:, 3] += 3 * torch.randn(6, 5)  # the context's last step
        _, predicted_earlier = model(earlier)
    assert torch.equal(contexts[1], contexts[0]) and torch.equal(predicted_future, predicted)
    assert not torch.isclose(z_changed, z_future).all(dim=-1).any()  # every target moved with its step
    assert torch.equal(z_one[:, [0, 2]], z_future[:, [0, 2]]) and not torch.allclose(z_one[:, 1], z_future[:, 1])
    # the check can fail: a change inside the context does move the context and the predictions
    assert not torch.allclose(contexts[3], contexts[0]) and not torch.allclose(predicted_earlier, predicted)


def test_a_step_with_no_valid_entry_gives_finite_gradients():
    z = _embeddings().requires_grad_()
    valid = torch.ones(16, 3, dtype=torch.bool)
    valid[:, 2] = False
    loss, acc = info_nce(z, _embeddings(seed=3), valid)
    loss.backward()
    assert torch.isfinite(z.grad).all() and torch.isnan(acc[2])


def test_windows_never_cross_episode_boundaries():
    episode = np.array([0] * 6 + [1] * 3 + [2] * 8)
    starts = window_starts(episode, context_length=4)
    assert set(starts) == {0, 1, 2, 9, 10, 11, 12, 13}  # episode 1 is shorter than a context
    obs = torch.arange(len(episode), dtype=torch.float32)[:, None]
    windows, valid = gather_windows(obs, episode, starts, length=7, context_length=4)
    for s, w, v in zip(starts, windows[:, :, 0].long().numpy(), valid.numpy()):
        assert (episode[w[:4]] == episode[s]).all()
        assert (v == (episode[w[4:]] == episode[s]) & (w[4:] == s + np.arange(4, 7))).all()


def test_model_shapes(tiny_cfg):
    model = CPC((5, 7, 3), tiny_cfg.cpc)
    z_future, predicted = model(torch.zeros(4, 7, 5, 7, 3))
    assert z_future.shape == predicted.shape == (4, 3, 8)
    assert embed(model, np.zeros((9, 5, 7, 3), np.float32)).shape == (9, 8)


def test_training_is_deterministic_and_learns(tiny_cfg, tiny_data):
    data = read_parquet(tiny_data[0])
    cfg = tiny_cfg.cpc.model_copy(update={"epochs": 3})
    a = train_cpc(data.obs, data.episode, cfg, seed=0, progress=False)
    b = train_cpc(data.obs, data.episode, cfg, seed=0, progress=False)
    for (name, p), q in zip(a.model.state_dict().items(), b.model.state_dict().values()):
        assert torch.equal(p, q), name
    assert a.loss < math.log(cfg.batch_size)  # better than chance
    assert len(a.accuracy) == cfg.predict_length


def test_nan_loss_stops_with_clear_message(tiny_cfg, tiny_data):
    data = read_parquet(tiny_data[0])
    obs = data.obs.copy()
    obs[3] = np.nan
    with pytest.raises(TrainingError, match=r"^cpc.learning_rate: the CPC loss became nan at step 0 \(epoch 0\)"):
        train_cpc(obs, data.episode, tiny_cfg.cpc, seed=0, progress=False)


def test_too_short_trajectories_are_refused(tiny_cfg):
    with pytest.raises(ValueError, match="context_length"):
        train_cpc(np.zeros((3, 2), np.float32), np.array([0, 1, 2]), tiny_cfg.cpc, seed=0, progress=False)


def test_save_load_round_trip(tiny_cfg, tmp_path):
    model = CPC((5, 7, 3), tiny_cfg.cpc)
    model.obs_mean.fill_(0.25)
    save_cpc(model, tiny_cfg.cpc, str(tmp_path / "cpc.pt"))
    loaded = load_cpc(tmp_path / "cpc.pt")
    x = np.random.default_rng(0).random((6, 5, 7, 3), dtype=np.float32)
    assert np.array_equal(embed(model, x), embed(loaded, x))


@pytest.mark.parametrize("damage", ["missing", "truncated", "garbage"])
def test_damaged_checkpoint_names_the_file(tiny_cfg, tmp_path, damage):
    path = tmp_path / "cpc.pt"
    if damage != "missing":
        save_cpc(CPC((5, 7, 3), tiny_cfg.cpc), tiny_cfg.cpc, str(path))
        blob = path.read_bytes()
        path.write_bytes(blob[: len(blob) // 2] if damage == "truncated" else b"not a checkpoint" * 10)
    with pytest.raises(DataError, match=str(path)):
        load_cpc(path)


@pytest.mark.parametrize("obs_shape", [(5, 7, 3), (3,), (18,), (1,)])
def test_conv_encoder_takes_grids_and_state_vectors(tiny_cfg, obs_shape, tmp_path):
    cfg = tiny_cfg.cpc.model_copy(update={"encoder": "conv"})
    model = CPC(obs_shape, cfg)
    z_future, predicted = model(torch.zeros(4, 7, *obs_shape))
    assert z_future.shape == predicted.shape == (4, 3, 8)
    assert sum(isinstance(m, (torch.nn.Conv1d, torch.nn.Conv2d)) for m in model.encoder.modules()) == 2
    save_cpc(model, cfg, str(tmp_path / "cpc.pt"))
    x = np.random.default_rng(0).random((6, *obs_shape), dtype=np.float32)
    assert np.array_equal(embed(model, x), embed(load_cpc(tmp_path / "cpc.pt"), x))


def test_conv_encoder_learns_on_the_maze(tiny_cfg, tiny_data):
    data = read_parquet(tiny_data[0])
    cfg = tiny_cfg.cpc.model_copy(update={"encoder": "conv", "epochs": 3})
    assert train_cpc(data.obs, data.episode, cfg, seed=0, progress=False).loss < math.log(cfg.batch_size)


def test_window_stride_shortens_an_epoch(tiny_cfg, tiny_data):
    data = read_parquet(tiny_data[0])
    full = train_cpc(data.obs, data.episode, tiny_cfg.cpc, seed=0, progress=False)
    cfg = tiny_cfg.cpc.model_copy(update={"window_stride": 3})
    strided = train_cpc(data.obs, data.episode, cfg, seed=0, progress=False)
    steps = lambda r: r.curve[-1]["step"]  # noqa: E731
    assert steps(strided) == max(1, full.windows // 3 // cfg.batch_size) < steps(full)


def test_walk_negatives_draw_each_batch_from_one_walk_in_proportion_to_its_windows():
    episode = np.repeat(np.arange(4), [30, 30, 30, 90])
    starts = window_starts(episode, 5)
    rng = np.random.default_rng(0)
    drawn = list(batches(starts, episode, 8, 400, rng, "walk"))
    walks = [np.unique(episode[rows]) for rows in drawn]
    assert all(len(w) == 1 and len(rows) == 8 for w, rows in zip(walks, drawn))
    assert all(np.isin(rows, starts).all() for rows in drawn)
    share = np.mean([w[0] == 3 for w in walks])
    assert share == pytest.approx(86 / (3 * 26 + 86), abs=0.06)  # the long walk, by its window starts


def test_batch_negatives_are_slices_of_one_shuffle_of_every_start():
    episode = np.repeat(np.arange(3), 20)
    starts = window_starts(episode, 4)
    drawn = list(batches(starts, episode, 6, 5, np.random.default_rng(1), "batch"))
    assert np.array_equal(np.concatenate(drawn), np.random.default_rng(1).permutation(starts)[:30])
    assert len({int(np.unique(episode[rows]).size) for rows in drawn} - {1}) > 0  # batches mix walks


def test_cpc_never_trains_on_the_held_out_walks_and_the_gate_reads_them(tiny_cfg, tiny_data):
    """Noise in place of the held-out walks leaves the trained weights and the training accuracy
    as they were; only the held-out accuracy falls, and the gate fails on it."""
    from pcrl.representation.cpc import check_quality, held_out_split

    data = read_parquet(tiny_data[0])
    cfg = tiny_cfg.cpc.model_copy(update={"epochs": 3, "held_out": 0.25, "min_accuracy_ratio": 1.5})
    clean = train_cpc(data.obs, data.episode, cfg, seed=0, progress=False)
    _, held = held_out_split(data.episode, window_starts(data.episode, cfg.context_length), cfg.held_out, 0)
    walks = np.unique(data.episode[held])
    assert len(walks) == 3 and clean.held_out_trajectories == 3  # a quarter of 12 walks
    check_quality(clean, cfg, data.obs)  # learnt: passes on held-out walks like the training ones
    assert clean.held_out_windows == len(held)
    noisy = data.obs.copy()
    inside = np.isin(data.episode, walks)
    noisy[inside] = np.random.default_rng(1).permutation(noisy[inside].reshape(-1)).reshape(noisy[inside].shape)
    blind = train_cpc(noisy, data.episode, cfg, seed=0, progress=False)
    for (name, p), q in zip(clean.model.state_dict().items(), blind.model.state_dict().values()):
        assert torch.equal(p, q), name  # the input statistics included
    assert blind.accuracy == clean.accuracy and blind.held_out_accuracy != clean.held_out_accuracy
    with pytest.raises(TrainingError, match="cpc.min_accuracy_ratio: held-out top-1 accuracy"):
        check_quality(blind, cfg, noisy)


def test_the_held_out_share_leaves_walks_on_both_sides(tiny_data):
    from pcrl.representation.cpc import held_out_split

    episode = read_parquet(tiny_data[0]).episode
    starts = window_starts(episode, 4)
    for share in (0.01, 0.5, 0.99):
        train, held = held_out_split(episode, starts, share, seed=0)
        assert len(np.unique(episode[held])) == min(11, max(1, round(share * 12)))
        assert not set(episode[train]) & set(episode[held]) and len(train) + len(held) == len(starts)
    assert not np.array_equal(held_out_split(episode, starts, 0.5, 0)[1], held_out_split(episode, starts, 0.5, 1)[1])
    with pytest.raises(ValueError, match="cpc.held_out: one trajectory holds every window"):
        held_out_split(np.zeros(30, int), np.arange(20), 0.5, seed=0)


def test_the_gate_on_a_maze_of_three_cells_says_why_no_encoder_can_learn(tiny_cfg):
    """Walks over 3 cells: every window looks like a third of the batch, the gate cannot be met by
    training longer, and the advice says so."""
    from pcrl.envs.maze import Maze
    from pcrl.representation.cpc import check_quality

    maze = Maze.parse("#####\n#..G#\n#####")
    rng = np.random.default_rng(0)
    cells = np.clip(np.cumsum(rng.choice([-1, 1], size=(20, 30)), axis=1) % 4, 0, 2)  # 20 walks along the row
    obs = np.eye(3, dtype=np.float32)[cells.reshape(-1)]
    episode = np.repeat(np.arange(20), 30)
    assert maze.n_free == 3
    cfg = tiny_cfg.cpc.model_copy(update={"min_accuracy_ratio": 5.0, "held_out": 0.25})
    result = train_cpc(obs, episode, cfg, seed=0, progress=False)
    with pytest.raises(TrainingError, match=r"cpc.min_accuracy_ratio: held-out .* visit only 3 distinct states"):
        check_quality(result, cfg, obs)


def test_a_checkpoint_of_other_settings_or_weights_says_what_does_not_fit(tiny_cfg, tmp_path):
    """Not cut mid-sentence: the key the settings lack, the weights the model misses."""
    path = tmp_path / "cpc.pt"
    save_cpc(CPC((5, 7, 3), tiny_cfg.cpc), tiny_cfg.cpc, str(path))
    blob = torch.load(path, weights_only=True)
    del blob["config"]["held_out"]  # a checkpoint of a code version without the key
    torch.save(blob, path)
    with pytest.raises(DataError, match=r"checkpoint of other settings \(held_out: Field required\); retrain it"):
        load_cpc(path)
    save_cpc(CPC((5, 7, 3), tiny_cfg.cpc), tiny_cfg.cpc, str(path))
    blob = torch.load(path, weights_only=True)
    blob["state_dict"].pop(next(iter(blob["state_dict"])))
    torch.save(blob, path)
    with pytest.raises(DataError, match=r"for CPC: Missing key\(s\) in state_dict: "):
        load_cpc(path)


def test_first_line_keeps_the_line_a_colon_announces_and_marks_a_cut():
    from pcrl.errors import first_line

    announced = ValueError("Error(s) in loading:\n\tMissing key(s): w.\n\tmore")
    assert first_line(announced) == "Error(s) in loading: Missing key(s): w."
    assert first_line(ValueError("x" * 300)) == "x" * 199 + "…"
    assert first_line(ValueError("")) == "ValueError"
