# Mode changes, faults and their clearing, start and stop (topic /balancer/events). Mirrors Event_.
# The kinds are balancer::LoopEvent (rt/loop/include/balancer/rt/loop/events.hpp); value and measure are
# explained there per kind; text is the log line.
uint8 SENSORS_FRESH=0
uint8 BALANCING=1
uint8 RESUMED=2
uint8 IMU_STALE=3
uint8 ENCODER_STALE=4
uint8 MOTOR_STALE=5
uint8 FELL=6
uint8 OVERRUN=7
uint8 CAN_ERROR_LEVEL=8
uint8 STOP_SENT=9
uint8 STARTED=10
uint8 STOPPING=11
uint8 ARMED=12
uint8 DISARMED=13
uint8 EMERGENCY_STOP=14
uint8 CONTROLLER_SELECTED=15
uint8 COMMAND_REJECTED=16
uint8 COMMAND_QUEUE_FULL=17
uint8 FAULT=18
uint8 FAULT_LATCHED=19
uint8 WAITING_UPRIGHT=20
uint8 STARTED_DISARMED=21
uint8 DRIVER_FAULT=22
uint8 CAN_LINK=23
uint8 ARM_EXPIRED=24
uint8 GAP_ROUTINE=25
int64 stamp_ns
uint64 sequence_number
uint8 kind
int64 value
float64 measure
string<=96 text
