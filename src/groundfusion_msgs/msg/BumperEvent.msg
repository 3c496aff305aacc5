# A bumper press or release of the Kobuki base, as kobuki_msgs/BumperEvent
# (published on /mobile_base/events/bumper).
uint8 LEFT   = 0
uint8 CENTER = 1
uint8 RIGHT  = 2

uint8 RELEASED = 0
uint8 PRESSED  = 1

uint8 bumper
uint8 state
