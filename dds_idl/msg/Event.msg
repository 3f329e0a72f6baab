# Mode changes, faults and their clearing, start and stop (topic /balancer/events). Mirrors Event_.
int64 stamp_ns
uint64 sequence_number
uint8 kind
int64 value
float64 measure
string<=96 text
