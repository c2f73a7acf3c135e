"""The two-stage grasp network shared by FGC-GraspNet, its ablation and the GraspNet baseline.

Stage 1: PointNet++ backbone -> seeds -> ``ApproachNet`` (objectness + view scores); the
top view of each seed gives an approach and its template frame (in-plane angle 0).
Stage 2: ``CloudCrop`` around each seed in that frame -> ``OperationNet``.

During training (``labels`` given) the targets are matched to the seeds between the two
stages (``fgc_sim.nets.targets``), and the crop is centred on the matched label point in
the label's own view frame, as GraspNet trains; at inference the crop is centred on the
seed in the predicted template frame.

Forward output (``dict``), B clouds, S seeds, V views, A angles, D depths:

=====================  ================  ==================================================
key                    shape             meaning
=====================  ================  ==================================================
``objectness``         (B, 2, S)         logits (class 1 = on an object)
``view_score``         (B, S, V)         predicted best score per template view
``top_view``           (B, S) long       argmax view
``approach``           (B, S, 3)         ``-views[top_view]`` (camera frame)
``view_rot``           (B, S, 3, 3)      template frame of the top view (angle 0)
``grasp_score``        (B, S, A, D)      score per (angle, depth)
``angle_logits``       (B, S, A)         FGC; (B, S, A, D) per depth without depth classes
``depth_logits``       (B, S, D)         only with depth classification
``grasp_width``        (B, S, D)         FGC (metres); (B, S, A, D) without depth classes
``grasp_offset``       (B, S, A, D)      with ``centre_offset``: grasp centre along the closing axis (m)
``crop_center``        (B, S, 3)         centre the crop used
``crop_rot``           (B, S, 3, 3)      frame the crop used
``seed_xyz``           (B, S, 3)         seeds (grasp centres at inference)
``seed_inds``          (B, S) long       seeds' indices in the input cloud
``seed_features``      (B, C, S)
``sa1_xyz`` ...        see backbone      backbone levels (``sa{1..4}_xyz/_features/_inds``)
``input_xyz``          (B, N, 3)         the input cloud
``input_normals``      (B, N, 3)         its normals (only with ``input_normals``)
``targets``            dict              only when ``labels`` are passed (targets.py keys)
=====================  ================  ==================================================
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, cast

import torch
from torch import Tensor, nn

from fgc_sim.nets import pointops as po
from fgc_sim.nets.backbone import Neighbourhoods, PointNet2Backbone, SetAbstraction
from fgc_sim.nets.config import NetConfig
from fgc_sim.nets.geometry import approach_frames, template_views
from fgc_sim.nets.heads import ApproachNet, CloudCrop, OperationNet
from fgc_sim.nets.targets import DEFAULT_MATCH_RADIUS, CloudLabels, PreparedLabels, batch_targets, prepare_labels

#: The centre-offset output is in centimetres (the head's raw output x 0.01 m): offsets of a
#: few centimetres are then outputs of order 1, where a freshly initialised head starts.
OFFSET_UNIT = 0.01


class GraspNetwork(nn.Module):
    """Config-driven two-stage network (see the module docstring for its outputs)."""

    views: Tensor  # (V, 3) template view directions, a non-persistent buffer

    def __init__(self, cfg: NetConfig):
        super().__init__()
        self.cfg = cfg
        self.backbone = PointNet2Backbone(cfg)
        self.approach_net = ApproachNet(cfg.seed_feature_dim, cfg.num_view, cfg.approach_hidden)
        src_dim = cfg.sa[0].mlp[-1] if cfg.crop.source == "sa1" else 0
        self.crop = CloudCrop(cfg.crop, src_dim, normals=cfg.input_normals)
        a, d = cfg.num_angle, cfg.num_depth
        out = a * d + a + d + d if cfg.depth_classification else 3 * a
        if cfg.centre_offset:
            out += a * d if cfg.depth_classification else a
        self.operation = OperationNet(self.crop.out_dim, cfg.operation_mlp, out)
        self.register_buffer("views", template_views(cfg.num_view), persistent=False)
        # How training seeds find their label points (a training choice, not part of the config).
        self.match_radius = DEFAULT_MATCH_RADIUS
        self.matching = "own_object"
        self.crop_frame = "label"
        # Teacher views: each seed's best labelled view ("best") or one drawn in proportion to
        # the view scores ("sample"), so the RD-head also learns the views ranked below the top.
        self.teacher_choice = "best"

    # -- stages --------------------------------------------------------------------------

    def stage1(self, points: Tensor, neighbourhoods: Neighbourhoods | None = None) -> dict[str, Any]:
        end = self.backbone(points, neighbourhoods)
        end["input_xyz"] = points[..., :3]
        if self.cfg.input_normals:
            end["input_normals"] = points[..., 3:6]
        objectness, view_score = self.approach_net(end["seed_features"])
        top_score, top_view = view_score.max(dim=2)
        approach = -self.views[top_view]
        end.update(
            objectness=objectness,
            view_score=view_score,
            top_view=top_view,
            top_view_score=top_score,
            approach=approach,
            view_rot=approach_frames(approach),
        )
        return end

    def stage2(self, end: dict[str, Any], centres: Tensor, rot: Tensor) -> dict[str, Any]:
        cfg = self.cfg
        normals = end.get("input_normals")
        if cfg.crop.source == "sa1":
            xyz, feats = end["sa1_xyz"], end["sa1_features"]
            if normals is not None:  # the SA1 points are input points: their own normals
                normals = po.gather_xyz(normals, end["sa1_inds"])
        else:
            xyz, feats = end["input_xyz"].contiguous(), None
        x = self.operation(self.crop(centres, rot, xyz, feats, normals))  # (B, out, S, H)
        b, _, s, _ = x.shape
        a, d = cfg.num_angle, cfg.num_depth
        if cfg.depth_classification:
            x = x[..., 0]  # (B, out, S)
            end["grasp_score"] = x[:, : a * d].reshape(b, a, d, s).permute(0, 3, 1, 2)
            end["angle_logits"] = x[:, a * d : a * d + a].transpose(1, 2)
            end["grasp_width"] = x[:, a * d + a : a * d + a + d].transpose(1, 2)
            end["depth_logits"] = x[:, a * d + a + d : a * d + a + 2 * d].transpose(1, 2)
            if cfg.centre_offset:
                end["grasp_offset"] = OFFSET_UNIT * x[:, a * d + a + 2 * d :].reshape(b, a, d, s).permute(0, 3, 1, 2)
        else:
            end["grasp_score"] = x[:, :a].permute(0, 2, 1, 3)  # (B, S, A, D)
            end["angle_logits"] = x[:, a : 2 * a].permute(0, 2, 1, 3)
            end["grasp_width"] = x[:, 2 * a : 3 * a].permute(0, 2, 1, 3)
            if cfg.centre_offset:
                end["grasp_offset"] = OFFSET_UNIT * x[:, 3 * a :].permute(0, 2, 1, 3)
        end["crop_center"], end["crop_rot"] = centres, rot
        return end

    def forward(
        self,
        points: Tensor,
        labels: Sequence[CloudLabels | PreparedLabels] | None = None,
        teacher_views: float = 0.0,
        generator: torch.Generator | None = None,
        neighbourhoods: Neighbourhoods | None = None,
    ) -> dict[str, Any]:
        """``points`` (B, N, ``cfg.point_channels``) in the camera frame; ``labels`` for training.

        With labels the RD-head is trained at the predicted top view of each seed (as
        GraspNet does), except that a ``teacher_views`` fraction of the seeds that have a
        labelled grasp (drawn with ``generator``) use their best labelled view instead.
        Why: with sparse labels a predicted view early in training almost never holds a
        grasp, so the RD-head would only ever see all-zero score tables. ``neighbourhoods``
        (``PointNet2Backbone.neighbourhoods`` of these points, or of a rigid motion of them)
        skips the backbone's index work. Seeds find their label points by
        ``self.matching`` / ``self.match_radius`` (``fgc_sim.nets.targets``).
        """
        end = self.stage1(points, neighbourhoods)
        if labels is None:
            return self.stage2(end, end["seed_xyz"], end["view_rot"])
        args = (self.cfg.num_angle, self.cfg.num_depth, self.match_radius, self.matching, self.crop_frame)
        prepared = [prepare_labels(lab) if isinstance(lab, CloudLabels) else lab for lab in labels]
        top_view = end["top_view"]
        tg = batch_targets(prepared, end["seed_xyz"], end["seed_inds"], top_view, *args)
        if teacher_views > 0:
            view_t = tg["view_score"]
            best_score, best_view = view_t.max(dim=2)
            if self.teacher_choice == "sample":  # any labelled view, in proportion to its score
                weights = view_t.clamp_min(0).flatten(0, 1).cpu() + 1e-12
                picks = torch.multinomial(weights, 1, generator=generator)[:, 0]
                best_view = picks.reshape(best_view.shape).to(best_view.device)
            draw = torch.rand(best_score.shape, generator=generator, device="cpu").to(best_score.device)
            teach = (best_score > 0) & (draw < teacher_views)
            if bool(teach.any()):
                top_view = torch.where(teach, best_view, top_view)
                tg = batch_targets(prepared, end["seed_xyz"], end["seed_inds"], top_view, *args)
        end["train_view"] = top_view
        end["targets"] = tg
        return self.stage2(end, tg["crop_center"], tg["crop_rot"])

    def forward_views(self, points: Tensor, views_per_seed: int = 1) -> list[dict[str, Any]]:
        """Inference at each seed's ``views_per_seed`` best views: one output dict per view rank.

        Rank 0 is ``forward(points)``. Why more: a seed's top view is often not one that holds a
        grasp (the view scores are learned from sparse labels), and a lower-ranked one may;
        the RD-head scores each candidate and the decode keeps the best. Stage 1 runs once;
        stage 2 once per rank.
        """
        if views_per_seed < 1:
            raise ValueError(f"views_per_seed must be >= 1, not {views_per_seed}")
        end = self.stage1(points)
        ranked = end["view_score"].topk(min(views_per_seed, self.cfg.num_view), dim=2).indices  # (B, S, k)
        outs = []
        for r in range(ranked.shape[2]):
            e = dict(end, **self.at_view(end["view_score"], ranked[..., r]))
            outs.append(self.stage2(e, e["seed_xyz"], e["view_rot"]))
        return outs

    def at_view(self, view_score: Tensor, view: Tensor) -> dict[str, Tensor]:
        """The stage-1 keys that follow from each seed's chosen ``view`` (B, S): its score, approach and frame."""
        approach = -self.views[view]
        return dict(
            top_view=view,
            top_view_score=view_score.gather(2, view[..., None])[..., 0],
            approach=approach,
            view_rot=approach_frames(approach),
        )

    # -- speed -----------------------------------------------------------------------------

    def dense_modules(self) -> list[nn.Module]:
        """The modules that hold all the dense arithmetic: shared MLPs, attention, heads.

        Point operations (FPS, ball and cylinder queries, gathers) stay outside: they are
        index work with data-dependent shapes, and in training they are cached.
        """
        mods: list[nn.Module] = [cast(SetAbstraction, sa).mlp for sa in self.backbone.sa]
        mods += [self.backbone.fp1.mlp, self.backbone.fp2.mlp, self.approach_net, self.crop.mlp, self.operation]
        return mods

    def compile_dense(self) -> None:
        """``torch.compile`` the dense arithmetic in place (parameter names stay the same).

        Each of ``dense_modules`` and the crop's local attention (called channel-last through
        ``LocalAttention.forward_last``) is compiled for fixed shapes; the first step at a new
        batch size recompiles once.
        """
        import torch._dynamo.config as dynamo_config

        # ``m.compile()`` compiles each leaf layer (``PointwiseConv``, ``PointwiseBN``) as its own
        # graph: Dynamo skips ``nn.Module``'s call code. One graph per block through a function
        # of this file was measured slower on the CPU (7.45 against 9.50 eager samples/s at
        # ``cpu``, one thread; docs/results.md "Speed"), so the layers stay separate. Dynamo
        # caches compiled code per Python function, not per module: every instance of a layer
        # class is a recompile of the same ``forward``, and past the limit the rest would
        # silently run eager, so the limit counts every layer (train, no-grad and eval variants).
        modules = list(self.dense_modules())
        layers = sum(1 for m in modules for _ in m.modules())
        dynamo_config.recompile_limit = max(dynamo_config.recompile_limit, 4 * layers + 8)
        for m in modules:
            m.compile(dynamic=False)
        att = self.crop.attention
        if att is not None:
            # deliberate: an instance attribute shadows the method (uncompile_dense deletes it)
            att.forward_last = torch.compile(att.forward_last, dynamic=False)  # type: ignore[method-assign]

    def uncompile_dense(self) -> None:
        """Undo ``compile_dense`` (eager execution again), e.g. when the compiler is unavailable."""
        for m in self.dense_modules():
            m._compiled_call_impl = None
        att = self.crop.attention
        if att is not None and "forward_last" in vars(att):
            del att.forward_last

    # -- bookkeeping ---------------------------------------------------------------------

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())

    def parameter_counts(self) -> dict[str, int]:
        parts = {
            "backbone": self.backbone,
            "approach": self.approach_net,
            "crop": self.crop,
            "operation": self.operation,
        }
        out = {k: sum(p.numel() for p in m.parameters()) for k, m in parts.items()}
        out["total"] = self.num_parameters()
        return out

    def checkpoint(self, **extra: Any) -> dict[str, Any]:
        """A ``torch.save``-able dict: config, weights and ``extra``."""
        return {"config": self.cfg.to_dict(), "state_dict": self.state_dict(), **extra}


def build_model(cfg: NetConfig) -> GraspNetwork:
    """The network class for ``cfg.model`` (``FGCGraspNet`` or ``GraspNetBaseline``)."""
    if cfg.model == "baseline":
        from fgc_sim.nets.graspnet_baseline import GraspNetBaseline

        return GraspNetBaseline(cfg)
    from fgc_sim.nets.fgc_graspnet import FGCGraspNet

    return FGCGraspNet(cfg)


def load_checkpoint(ckpt: dict[str, Any] | str, map_location: str | torch.device = "cpu") -> GraspNetwork:
    """Rebuild a network from ``GraspNetwork.checkpoint()`` output (or a file holding it)."""
    state = ckpt if isinstance(ckpt, dict) else torch.load(ckpt, map_location=map_location, weights_only=True)
    model = build_model(NetConfig.from_dict(state["config"]))
    model.load_state_dict(state["state_dict"])
    return model


__all__ = ["GraspNetwork", "build_model", "load_checkpoint"]
