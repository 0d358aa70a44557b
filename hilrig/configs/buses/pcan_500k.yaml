# A real rig: PEAK PCAN-USB at 500 kbit/s. Any python-can interface works the same way
# (kvaser, slcan, ixxat, vector, ...): set interface, channel and bitrate.
interface: pcan
channel: PCAN_USBBUS1
bitrate: 500000
