"""Plain-torch point ops against brute force, and the PointNet++ pieces built on them."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from fcbv.models.ops import ball_query, farthest_point_sample, flat_edge_index, gather_points, knn, knn_interpolate, principal_turn
from fcbv.models.pointnet2 import PointNet2, PointNet2Config
from fakes import tiny_network, turn_about_z



@pytest.fixture()
def clouds() -> torch.Tensor:
    return torch.rand(3, 100, 3, generator=torch.Generator().manual_seed(0))


def test_farthest_point_sample_matches_the_greedy_definition(clouds) -> None:
    got = farthest_point_sample(clouds, 12)
    for b, pts in enumerate(clouds.numpy()):
        chosen = [0]
        for _ in range(11):
            d = np.min(((pts[:, None] - pts[chosen][None]) ** 2).sum(-1), axis=1)
            chosen.append(int(np.argmax(d)))
        assert got[b].tolist() == chosen
    with pytest.raises(ValueError, match="cannot sample 101 of 100"):
        farthest_point_sample(clouds, 101)


def test_knn_and_ball_query_match_brute_force(clouds) -> None:
    query = clouds[:, :10]
    index, dist = knn(clouds, query, 5)
    for b in range(3):
        d = ((query[b, :, None] - clouds[b, None]) ** 2).sum(-1)
        expected = torch.argsort(d, dim=1)[:, :5]
        assert torch.equal(index[b], expected)
        torch.testing.assert_close(dist[b], torch.gather(d, 1, expected), atol=1e-6, rtol=0)
    radius = 0.25
    groups = ball_query(clouds, query, radius, 6)
    for b in range(3):
        for s in range(10):
            d = ((clouds[b] - query[b, s]) ** 2).sum(-1)
            inside = set(torch.nonzero(d <= radius**2).flatten().tolist())
            got = set(groups[b, s].tolist())
            assert got <= inside  # only points within the radius
            assert len(got) == min(6, len(inside))  # as many as there are, up to the limit
            assert groups[b, s, 0] == s  # nearest first: the centre itself


def test_knn_interpolate_is_inverse_distance_weighted(clouds) -> None:
    coarse, fine = clouds[:, :20], clouds[:, 20:25]
    x = torch.randn(3, 20, 4, generator=torch.Generator().manual_seed(1))
    got = knn_interpolate(x, coarse, fine, k=3)
    for b in range(3):
        for n in range(5):
            d = ((coarse[b] - fine[b, n]) ** 2).sum(-1)
            near = torch.argsort(d)[:3]
            w = 1.0 / d[near]
            torch.testing.assert_close(got[b, n], (x[b, near] * w[:, None]).sum(0) / w.sum(), atol=1e-4, rtol=1e-4)
    # on a coarse point itself the interpolation returns its feature
    torch.testing.assert_close(knn_interpolate(x, coarse, coarse[:, :3], k=3), x[:, :3], atol=1e-4, rtol=0)


def test_flat_edge_index_addresses_the_right_points() -> None:
    neighbours = torch.tensor([[[0, 2]], [[1, 1]]])  # B=2, S=1, K=2 into N=3
    edge = flat_edge_index(neighbours, 3)
    assert edge.tolist() == [[0, 2, 4, 4], [0, 0, 1, 1]]
    values = torch.arange(6.0).reshape(2, 3, 1)
    assert gather_points(values, neighbours).flatten().tolist() == [0.0, 2.0, 4.0, 4.0]


def test_pointnet2_shapes_gradients_and_bottleneck(clouds) -> None:
    net = PointNet2(tiny_network(out=7))
    out = net(clouds, clouds)
    assert out.shape == (3, 100, 7)
    out.square().sum().backward()
    for name, p in net.named_parameters():
        assert p.grad is not None and torch.isfinite(p.grad).all(), name
    levels = net.encode(clouds, clouds)
    assert [tuple(x.shape) for x, _ in levels] == [(3, 100, 3), (3, 32, 16), (3, 8, 32), (3, 1, 32)]
    # precomputed samples give the same result (what an exported graph is fed)
    net.eval()
    torch.testing.assert_close(net(clouds, clouds, net.sample_indices(clouds)), net(clouds, clouds))


def test_pointnet2_config_errors_name_the_problem() -> None:
    with pytest.raises(ValueError, match="propagation levels"):
        PointNet2Config(propagations=[dict(k=1, mlp=[8])])
    with pytest.raises(ValueError, match="must decrease"):
        PointNet2Config(set_abstractions=[dict(samples=8, radius=0.1, neighbours=4, mlp=[8]), dict(samples=16, radius=0.1, neighbours=4, mlp=[8])],
                        global_mlp=None, propagations=[dict(k=3, mlp=[8]), dict(k=3, mlp=[8])])


def test_gather_points_equals_torch_gather(clouds) -> None:
    index = torch.randint(0, clouds.shape[1], (clouds.shape[0], 7, 5), generator=torch.Generator().manual_seed(1))
    expected = torch.gather(clouds, 1, index.reshape(len(clouds), -1, 1).expand(-1, -1, 3)).reshape(*index.shape, 3)
    assert torch.equal(gather_points(clouds, index), expected)


def test_squared_distances_match_the_definition(clouds) -> None:
    from fcbv.models.ops import squared_distances

    a, b = clouds[:, :40], clouds[:, 40:]
    assert torch.allclose(squared_distances(a, b), (a[:, :, None] - b[:, None]).square().sum(-1), atol=1e-6)


def warmed_network(clouds: torch.Tensor, norm: str | None) -> tuple[PointNet2, torch.Tensor, torch.Tensor]:
    """A tiny PointNet++ on xyz + rgb whose BatchNorm statistics (with ``norm``) are away from
    (0, 1), with its input ``x`` and centred ``pos``."""
    torch.manual_seed(0)
    config = tiny_network(in_channels=6)
    config.norm = norm
    net = PointNet2(config)
    pos = clouds - clouds.mean(1, keepdim=True)
    x = torch.cat([pos, torch.rand_like(pos)], -1)
    net.train()
    net(x, pos)
    return net, x, pos


@pytest.mark.parametrize("norm", ["batch_norm", None])
def test_dense_grouping_equals_message_passing(clouds, norm) -> None:
    """The export's dense set abstraction (first layer per point, BatchNorm folded) computes what
    PyG's PointNetConv computes, in eval mode with non-trivial BatchNorm statistics and in
    training mode (batch statistics, gradients)."""
    from fcbv.models.pointnet2 import set_grouping

    net, x, pos = warmed_network(clouds, norm)
    for mode in (False, True):
        net.train(mode)
        torch.manual_seed(1)
        reference = net(x, pos)
        torch.manual_seed(1)
        dense = set_grouping(net, "dense")(x, pos)
        set_grouping(net, "message_passing")
        assert torch.allclose(dense, reference, atol=1e-5), mode
    with pytest.raises(ValueError, match="grouping must be one of"):
        set_grouping(net, "sparse")


@pytest.mark.parametrize("norm", ["batch_norm", None])
def test_projecting_before_the_interpolation_computes_the_same_propagation(clouds, norm) -> None:
    """``project_first`` (the first linear layer on the coarse points, then the k-NN
    interpolation) gives what PointNet++'s order gives, in eval mode with non-trivial BatchNorm
    statistics and in training mode, with the same gradients, at every level of the network
    (the global level's single point included)."""
    from fcbv.models.pointnet2 import set_propagation_order

    net, x, pos = warmed_network(clouds, norm)
    samples = [sa.samples for sa in net.config.set_abstractions]
    coarse, fine = [1, *reversed(samples)], [*reversed(samples), clouds.shape[1]]
    for mode in (False, True):
        outputs, grads = [], []
        for order in ("interpolate_first", "project_first"):
            set_propagation_order(net, order)
            assert all(fp.projects_first(s, n) == (order == "project_first") for fp, s, n in zip(net.propagations, coarse, fine))
            net.train(mode)
            net.zero_grad()
            torch.manual_seed(1)
            out = net(x, pos)
            out.square().sum().backward()
            outputs.append(out.detach())
            grads.append(torch.cat([p.grad.flatten() for p in net.parameters() if p.grad is not None]))
        assert torch.allclose(outputs[1], outputs[0], atol=1e-5), mode
        assert (grads[1] - grads[0]).abs().max() <= 1e-5 * grads[0].abs().max(), mode  # float rounding of sums in another order
    with pytest.raises(ValueError, match="order must be one of"):
        set_propagation_order(net, "sideways")


def test_projecting_first_is_kept_only_where_it_saves_multiply_adds() -> None:
    """A level whose coarse points are nearly as many as its fine ones, with a layer much wider
    than its input, interpolates first even when asked to project first."""
    from fcbv.models.pointnet2 import FeaturePropagation, PropagationConfig

    fp = FeaturePropagation(4, 0, PropagationConfig(3, [256]), order="project_first")
    assert not fp.projects_first(900, 1000)  # 900*4*256 + 1000*3*256 > 1000*4*256 + 1000*3*4
    assert fp.projects_first(10, 1000)
    fp.order = "interpolate_first"
    assert not fp.projects_first(10, 1000)



def test_principal_turn_is_the_eigenframe_and_ignores_the_cloud_s_turn() -> None:
    g = torch.Generator().manual_seed(0)
    # anisotropic in xy and skewed along its minor axis only (symmetric along the major one)
    pts = torch.randn(3, 400, 3, generator=g) * torch.tensor([0.4, 0.1, 0.01])
    pts[..., 1] = pts[..., 1] + 0.5 * pts[..., 1].clamp_min(0)
    pts = turn_about_z(pts - pts.mean(1, keepdim=True), 0.7)
    rotation = principal_turn(pts)
    torch.testing.assert_close(rotation @ rotation.transpose(1, 2), torch.eye(3).expand(3, 3, 3), atol=1e-5, rtol=0)
    torch.testing.assert_close(torch.linalg.det(rotation), torch.ones(3))
    for cloud, r in zip(pts, rotation):  # brute force: the major eigenvector of the xy covariance
        xy = cloud[:, :2]
        major = torch.linalg.eigh(xy.T @ xy / len(xy)).eigenvectors[:, -1]
        assert abs(float(r[0, :2] @ major)) == pytest.approx(1.0, abs=1e-5)
    framed = pts @ rotation.transpose(1, 2)
    assert torch.all(framed[..., 1].pow(3).mean(-1) > 0)  # the skewed axis points to its long tail
    for angle in (0.4, 2.0, -2.9, np.pi):
        turned = turn_about_z(pts, angle)
        torch.testing.assert_close(turned @ principal_turn(turned).transpose(1, 2), framed, atol=1e-4, rtol=0)
