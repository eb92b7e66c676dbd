"""Person tracking on the floor plane; the orientation step runs it per robot (``robot_tracks.RobotTracks``).

``PersonTracker`` gives ids that stay with a person (constant-velocity Kalman filter, gated
assignment); ``ExternalIdTracker`` keeps the ids of an external tracker and adds age and velocity;
``odom`` places people measured from a moving robot in its odometry frame. See README.md.
"""

from services.orientation.tracking.external_id_tracker import ExternalIdTracker
from services.orientation.tracking.measurement import MeasuredPerson
from services.orientation.tracking.odom import Pose2D, PoseJumpLimits, people_to_odom, pose_jump_reason
from services.orientation.tracking.params import TrackerParams
from services.orientation.tracking.person_tracker import PersonTracker
from services.orientation.tracking.result import TrackedPerson, TrackingResult

__all__ = [
    "ExternalIdTracker",
    "MeasuredPerson",
    "PersonTracker",
    "Pose2D",
    "PoseJumpLimits",
    "TrackedPerson",
    "TrackerParams",
    "TrackingResult",
    "people_to_odom",
    "pose_jump_reason",
]
