//! dancebot-servo: Dynamixel Protocol 2.0 and Feetech STS/SCS buses, the safe real-time
//! player, calibration, and a servo emulator on a pseudo-terminal.
