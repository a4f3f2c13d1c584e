"""The reconstruction baseline of the texture study (pcrl.representation.autoencoder)."""

import numpy as np
import pytest
import torch
from conftest import shipped

from pcrl.config import CpcConfig
from pcrl.envs.textures import make_texture, render
from pcrl.errors import DataError
from pcrl.representation.autoencoder import Autoencoder, load_autoencoder, save_autoencoder, train_autoencoder
from pcrl.representation.cpc import CPC, ConvEncoder

CFG = shipped(CpcConfig, encoder="conv", hidden_dim=8, embedding_dim=6, context_length=3, predict_length=2, epochs=6,
                batch_size=8, learning_rate=3e-3, standardize=True)  # fmt: skip


def frames(n_episodes=6, steps=20, size=16):
    rng = np.random.default_rng(0)
    theta = np.cumsum(rng.normal(0, 0.3, (n_episodes, steps)), axis=1).ravel()
    backgrounds = np.repeat(np.stack([make_texture("sand", size, rng) for _ in range(n_episodes)]), steps, axis=0)
    return render(theta, backgrounds), np.repeat(np.arange(n_episodes), steps)


def test_the_autoencoder_learns_to_reconstruct_with_cpcs_encoder():
    obs, episode = frames()
    result = train_autoencoder(obs, episode, CFG, seed=0, progress=False)
    assert result.loss < 0.8 * result.curve[0]["loss"]
    model = result.model
    assert isinstance(model.encoder, ConvEncoder)
    cpc = CPC(obs.shape[1:], CFG)  # the same encoder CPC trains: same layers, same sizes
    assert [p.shape for p in model.encoder.parameters()] == [p.shape for p in cpc.encoder.parameters()]
    assert model.embed(torch.from_numpy(obs[:4].astype(np.float32))).shape == (4, CFG.embedding_dim)


def test_training_follows_from_the_seed():
    obs, episode = frames()
    a = train_autoencoder(obs, episode, CFG, seed=1, progress=False)
    b = train_autoencoder(obs, episode, CFG, seed=1, progress=False)
    weights = zip(a.model.state_dict().values(), b.model.state_dict().values())
    assert a.loss == b.loss and all(torch.equal(x, y) for x, y in weights)


def test_a_saved_autoencoder_loads_back_to_the_same_embeddings(tmp_path):
    obs, episode = frames()
    model = train_autoencoder(obs, episode, CFG.model_copy(update={"epochs": 1}), seed=0, progress=False).model
    save_autoencoder(model, CFG, tmp_path / "ae.pt")
    loaded = load_autoencoder(tmp_path / "ae.pt")
    x = torch.from_numpy(obs[:5].astype(np.float32))
    assert torch.equal(model.embed(x), loaded.embed(x))


@pytest.mark.parametrize("content", [b"", b"not a checkpoint"])
def test_a_damaged_checkpoint_is_named(tmp_path, content):
    path = tmp_path / "ae.pt"
    path.write_bytes(content)
    with pytest.raises(DataError, match=f"{path}: unreadable autoencoder checkpoint"):
        load_autoencoder(path)


def test_the_decoder_gives_back_a_frame_of_the_input_size():
    model = Autoencoder((18, 18, 3), CFG)
    x = torch.zeros(2, 18 * 18 * 3)
    assert model.decoder(model.embed(x)).shape == x.shape
