# A cliff sensor of the Kobuki base seeing a drop (or the floor again), as
# kobuki_msgs/CliffEvent (published on /mobile_base/events/cliff).
uint8 LEFT   = 0
uint8 CENTER = 1
uint8 RIGHT  = 2

uint8 FLOOR = 0
uint8 CLIFF = 1

uint8 sensor
uint8 state
# distance to the floor when cliff is detected
uint16 bottom
