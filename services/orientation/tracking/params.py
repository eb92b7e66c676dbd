"""Every number the person trackers use, in one frozen dataclass with its unit.

The defaults are starting points chosen from the physics of walking people and a 10 fps camera,
not tuned: the tracking benchmark of the next session chooses them on validation streams only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace


@dataclass(frozen=True)
class TrackerParams:
    """Parameters of ``PersonTracker`` and ``ExternalIdTracker`` (units in each name or comment).

    Motion model (constant velocity on the floor plane, see ``kalman.py``):

    - ``acceleration_psd``: spectral density of the white-noise acceleration that drives the
      velocity, m^2/s^3. Over dt the velocity's variance grows by ``acceleration_psd * dt``; 0.5
      lets a walker change speed by about 0.7 m/s within one second (1 sigma).
    - ``measurement_std_m``: standard deviation of a measured floor position, m, per axis (the
      depth placement is within about 0.15 m at 3 m).
    - ``initial_velocity_std_mps``: standard deviation of the velocity of a newborn track, m/s
      (people walk at up to about 1.5 m/s); also the cap on a coasting track's velocity
      uncertainty when ``max_position_std_m`` is set.
    - ``edge_measurement_std_m``: standard deviation of a position measured from a detection box
      that touches the image's left or right border (``MeasuredPerson.at_image_edge``), m per axis
      (used only when larger than ``measurement_std_m``). Such a person is cut off: the placement
      comes from the visible part and lies up to a few tenths of a metre toward the image's middle,
      and a turning robot sees everyone enter at one edge and leave at the other. With the larger
      noise those measurements pair with a track (a wider gate for them) but barely move it, so a
      track leaving the image keeps the position and velocity of its last whole views.
    - ``height_gate_m``: a measurement whose height (``MeasuredPerson.height_m``, the top of the
      person's box above the floor: ``appearance.head_height_m``) differs from a track's (the
      median of its recent heights) by more than this is not paired with it, m (0: heights not
      used). People's heights differ by about 0.1 m (standard deviation), one person's measured
      height by a few centimetres; it keeps a person who comes back into view near where someone
      else stood from taking that person's id.
    - ``lost_after_s``: only a track unmeasured for at least this long is judged by its
      height, s (a track measured a moment ago is where its position says; one odd box must not
      cut it off and start a second track on the same person).
    - ``height_std_m``: standard deviation of a measured height about the track's, m: an allowed
      pair costs ``(difference / height_std_m)^2`` more.
    - ``reid_max_distance_m``: re-identification (``reidentify.py``): a young track (born at most
      ``reid_young_s`` ago) takes the id of a lost track (confirmed, unmeasured for at least
      ``lost_after_s``, last measured before the young one was born) whose position is within this
      distance, m, and whose height within ``reid_height_gate_m`` of its own (0: off). A turning
      robot's re-entering people who shifted or walked while unseen get their old id back.
      2.5 m: chosen on the validation worlds of the demo once colours forbade the pairs whose
      colours disagree (mean person IDF1 over a still, a turning and a sweeping robot: 1.0 m
      0.894, 2.0 m 0.898, 2.5 m 0.899, 3.5 m turning 0.805 against 0.832); it is the reach of a
      person without colours, one always half hidden by a neighbour.
    - ``reid_height_gate_m``: most height difference for that, m.
    - ``colour_gate``: where both the lost track and the young one have a colour signature
      (``common.colour_signature``, sent by the detector: the clothing colours), the most
      signature distance for a re-identification (0: colours not used there). With colours that
      agree, the pair may be up to ``reid_colour_max_distance_m`` apart, and a height difference
      up to ``reid_colour_height_gate_m`` is allowed; with colours that disagree it is not allowed
      at all. On validation worlds of the demo (``python -m benchmarks.bench_colour_signatures
      --frames 60 --seeds 10 11 12 13 14``) one person's views lie a median 0.004-0.008 from their
      own signature, and two people's 0.083-0.113 apart at the 1st percentile (in four of five
      worlds; the fifth has two people dressed alike).
    - ``pairing_colour_gate``: the frame-to-frame pairing of a track unseen for ``lost_after_s``
      is not allowed with a measurement whose signature is farther than this from the track's,
      until a view with colours has been paired with it (0: off): someone else came into view
      where the track's person stood. Wider than ``colour_gate``: a single view is noisier than
      the median of a young track's views.
    - ``pairing_colour_cost_cap``: in every frame-to-frame pairing whose track (from at least
      ``reidentify.MIN_LOST_COLOUR_SAMPLES`` views) and measurement both have colours, the colour
      difference costs ``min((distance / colour_std)^2, pairing_colour_cost_cap)`` beside the
      position's squared Mahalanobis distance (0: off): two people who pass close keep their ids,
      and a single odd view costs at most what a position at the gate's edge does.
    - ``edge_colours``: whether the signatures of people cut off at the image's side count (a
      turning robot sees everyone first at one side; those views are noisier but come first).
    - ``colour_std``: spread of one person's signature distance, the cost unit of a colour difference.
    - ``reid_colour_max_distance_m``: re-identification distance when the colours agree, m (people
      walk while the robot looks away).
    - ``reid_colour_height_gate_m``: most height difference then, m.
    - ``duplicate_distance_m``: a young track (born at most ``reid_young_s`` ago) within this
      distance of an unmeasured, confirmed older track of the same colours (``colour_gate``) is
      that track's person and takes its id (``reidentify.duplicate_pairs``), m (0: off): a view
      whose colours were off kept the person from their track and started the young one.
    - ``gallery_keep_s``: a confirmed track with colours that expires is remembered this long, s
      (``gallery.py``), and a young track of the same colours (``colour_gate``) within
      ``gallery_max_distance_m`` of where it was last takes its id back (0: off): a person who
      walked off while a turning robot looked away is back after the track expired. 60 s: on the
      validation worlds of the demo with a robot turning at 20 deg/s (and ``reid_max_distance_m``
      1.0 m, as then), person IDF1 0.814 -> 0.828
      (30 s: 0.820; 120 s: 0.828), still and sweeping robots unchanged (0.935, 0.920 -> 0.919).
    - ``gallery_max_distance_m``: most distance for that, m (6 and 12 m gave the same figures).
    - ``edge_confirms``: whether hits from boxes at the image's side count toward ``min_hits``
      (off: a track is confirmed, and published, only after ``min_hits`` measurements of the whole
      person; a person half out of the image is often placed far off, or not yet counted as seen).
    - ``edge_box_px``: how close to the border (pixels) a box edge counts as touching it.
    - ``max_position_std_m``: cap on a track's predicted position standard deviation, m (0: no
      cap). A track that coasts out of view for 15 s would otherwise be metres wide, and its gate
      would take whoever comes into view near it (``kalman.cap_uncertainty``).

    Association (``association.py``):

    - ``gate_chi2``: squared Mahalanobis distance of a measurement from a track's predicted
      position beyond which they are never paired; 9.21 is the 99 % quantile of chi-square with 2
      degrees of freedom.
    - ``gate_max_distance_m``: Euclidean cap on the same pairing, m, so that a track whose
      covariance has grown while coasting cannot take a measurement from across the room.

    Life cycle (``person_tracker.py``):

    - ``min_hits``: measurements a track needs before it is confirmed (sticky once reached).
    - ``tentative_max_misses``: frames a track that is not yet confirmed may go unmeasured before
      it is deleted (0: deleted at its first miss, so a one-frame false detection never lingers).
    - ``max_age_s``: seconds a confirmed track may go unmeasured while the camera could have seen
      it (``visibility.TrackView``: in the field of view and not hidden behind a nearer person)
      before it expires. Without a view every miss counts.
    - ``unseen_max_age_s``: seconds a confirmed track may coast in all, most of it where the
      camera could not see it (out of view, occluded), before it expires: a turning robot looks
      away from a group for most of each turn, and the group is still there when it looks back.
    - ``publish_coasting_s``: a confirmed track missed inside the camera's field of view (a
      detector miss, a brief occlusion) is still published, at its predicted position and without a detection, for up to
      this many seconds since its last measurement (0: only measured tracks are published). One
      missed frame would otherwise take the person out of the payload and out of their group.
    - ``coast_velocity_time_constant_s``: while a track coasts out of the camera's field of view,
      its velocity decays with this time constant, s (0: kept), so that a long coast moves the
      track by at most about speed times the constant: a standing person's velocity estimate is
      noise, and extrapolating it for 15 s would carry the track metres away. (In view, a walker
      missed for a few frames keeps walking.)
    - ``max_time_jump_s``: a frame newer than the last one by more than this resets every track
      (the stream was paused or replayed; predictions over such a gap mean nothing).

    Orientation (``orientation_smoothing.py``):

    - ``orientation_time_constant_s``: time constant of the exponential smoothing of each track's
      facing on the unit circle, s; the weight of a new measurement is ``1 - exp(-dt / tau)``
      (times its confidence), so the smoothing does not depend on the frame rate. 0 disables it.
      0.1 s: the lowest mean facing error on validation streams of the demo (docs/RESULTS.md
      section facing-smoothing).
    - ``fuse_heading``: also pull the facing toward the track's direction of motion while it
      walks (above ``heading_fusion_min_speed_mps``; people sometimes walk sideways or backwards,
      and the velocity of a young track is mostly noise). Off: on the demo it lowers the walkers'
      facing error but costs Setti F1 on a validation stream of short scenes (docs/RESULTS.md
      section facing-smoothing, ``python -m benchmarks.make_results --section facing-smoothing``).
    - ``heading_fusion_min_speed_mps``: speed above which the heading is fused, m/s.
    - ``heading_fusion_max_speed_mps``: speed above which it is not (no walker is that fast: the
      track took another person's measurement), m/s.
    - ``heading_fusion_weight``: weight in [0, 1] of the heading against the measured facing.
    """

    acceleration_psd: float = 0.5
    measurement_std_m: float = 0.15
    edge_measurement_std_m: float = 0.0
    edge_box_px: float = 1.0
    edge_confirms: bool = False
    height_gate_m: float = 0.0
    height_std_m: float = 0.05
    lost_after_s: float = 1.0
    reid_max_distance_m: float = 2.5
    reid_height_gate_m: float = 0.05
    reid_young_s: float = 1.0
    colour_gate: float = 0.08
    pairing_colour_gate: float = 0.1
    pairing_colour_cost_cap: float = 9.0
    edge_colours: bool = True
    colour_std: float = 0.02
    reid_colour_max_distance_m: float = 6.0
    reid_colour_height_gate_m: float = 0.1
    duplicate_distance_m: float = 0.5
    gallery_keep_s: float = 60.0
    gallery_max_distance_m: float = 6.0
    initial_velocity_std_mps: float = 1.0
    max_position_std_m: float = 0.3
    gate_chi2: float = 9.21
    gate_max_distance_m: float = 1.5
    min_hits: int = 3
    tentative_max_misses: int = 0
    max_age_s: float = 1.5
    unseen_max_age_s: float = 30.0
    coast_velocity_time_constant_s: float = 1.0
    publish_coasting_s: float = 0.5
    max_time_jump_s: float = 2.0
    orientation_time_constant_s: float = 0.1
    fuse_heading: bool = False
    heading_fusion_min_speed_mps: float = 0.5
    heading_fusion_max_speed_mps: float = 2.0
    heading_fusion_weight: float = 0.5

    @property
    def uses_colours(self) -> bool:
        """Whether the detections' colour signatures count for anything (see ``without_colours``)."""
        return self.colour_gate > 0 or self.pairing_colour_gate > 0 or self.pairing_colour_cost_cap > 0

    def without_colours(self) -> TrackerParams:
        """These parameters with every use of colour signatures off (position and height only)."""
        return replace(self, colour_gate=0.0, pairing_colour_gate=0.0, pairing_colour_cost_cap=0.0)

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type in ("float", float) and not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"TrackerParams.{f.name}: must be a finite number, got {value!r}")
        positive = (
            "measurement_std_m",
            "height_std_m",
            "colour_std",
            "initial_velocity_std_mps",
            "gate_chi2",
            "gate_max_distance_m",
            "max_age_s",
            "unseen_max_age_s",
            "max_time_jump_s",
        )
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"TrackerParams.{name}: must be > 0, got {getattr(self, name)!r}")
        for name in (
            "acceleration_psd",
            "orientation_time_constant_s",
            "edge_measurement_std_m",
            "edge_box_px",
            "height_gate_m",
            "lost_after_s",
            "reid_max_distance_m",
            "reid_height_gate_m",
            "reid_young_s",
            "colour_gate",
            "pairing_colour_gate",
            "pairing_colour_cost_cap",
            "reid_colour_max_distance_m",
            "reid_colour_height_gate_m",
            "duplicate_distance_m",
            "gallery_keep_s",
            "gallery_max_distance_m",
            "max_position_std_m",
            "coast_velocity_time_constant_s",
            "publish_coasting_s",
            "heading_fusion_min_speed_mps",
            "heading_fusion_max_speed_mps",
        ):
            if getattr(self, name) < 0:
                raise ValueError(f"TrackerParams.{name}: must be >= 0, got {getattr(self, name)!r}")
        if not isinstance(self.min_hits, int) or self.min_hits < 1:
            raise ValueError(f"TrackerParams.min_hits: must be an integer >= 1, got {self.min_hits!r}")
        if not isinstance(self.tentative_max_misses, int) or self.tentative_max_misses < 0:
            raise ValueError(f"TrackerParams.tentative_max_misses: must be an integer >= 0, got {self.tentative_max_misses!r}")
        if not 0.0 <= self.heading_fusion_weight <= 1.0:
            raise ValueError(f"TrackerParams.heading_fusion_weight: must be in [0, 1], got {self.heading_fusion_weight!r}")
