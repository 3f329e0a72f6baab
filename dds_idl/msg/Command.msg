# Commands to balancerd, off unless enabled in its config (topic /balancer/command). Mirrors Command_.
uint8 ARM=0
uint8 DISARM=1
uint8 ESTOP=2
uint8 SELECT_CONTROLLER=3
uint8 IDENTIFY_GAP=4
uint64 sequence_number
uint8 command
string<=16 controller
