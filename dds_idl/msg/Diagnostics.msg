# Loop and device health, about 10 Hz (topic /balancer/diagnostics). Mirrors Diagnostics_.
# Latency and compute percentiles are since start; bus_load is over the last interval; a device
# age of -1 means nothing received yet. loop_state as in State.msg.
uint8 CAN_ERROR_ACTIVE=0
uint8 CAN_ERROR_WARNING=1
uint8 CAN_ERROR_PASSIVE=2
uint8 CAN_BUS_OFF=3
int64 stamp_ns
uint64 sequence_number
uint8 loop_state
uint64 cycles
uint64 overruns
float64 rate_hz
float64 latency_p50_us
float64 latency_p99_us
float64 latency_max_us
float64 compute_p50_us
float64 compute_p99_us
float64 compute_max_us
float64 imu_age_s
float64 left_status_age_s
float64 right_status_age_s
uint32 encoder_failures
uint64 encoder_parity_errors
uint64 can_rx_frames
uint64 can_tx_frames
uint64 can_kernel_drops
uint64 can_tx_enobufs
uint64 can_error_frames
uint8 can_error_level
float64 bus_load
uint64 state_samples_dropped
uint64 log_records_dropped
