# centre and size in pixels
Pose2D center
Vector2 size
