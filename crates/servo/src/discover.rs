//! Serial port discovery, like LeRobot's find-port: every port, with USB VID:PID where the
//! adapter reports one, and the FTDI latency timer (16 ms by default; 1 ms is what a
//! servo bus wants).

use serde::Serialize;

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct PortInfo {
    pub path: String,
    pub vid: Option<u16>,
    pub pid: Option<u16>,
    pub manufacturer: Option<String>,
    pub product: Option<String>,
    pub serial_number: Option<String>,
    pub latency_timer_ms: Option<u32>,
}

/// Ports the OS knows (sysfs; no libudev needed).
pub fn list_ports() -> Result<Vec<PortInfo>, String> {
    let ports = serialport::available_ports().map_err(|e| e.to_string())?;
    Ok(ports
        .into_iter()
        .map(|p| {
            let name = p.port_name.rsplit('/').next().unwrap_or("").to_string();
            let latency = std::fs::read_to_string(format!(
                "/sys/bus/usb-serial/devices/{name}/latency_timer"
            ))
            .ok()
            .and_then(|s| s.trim().parse().ok());
            let mut info = PortInfo {
                path: p.port_name,
                vid: None,
                pid: None,
                manufacturer: None,
                product: None,
                serial_number: None,
                latency_timer_ms: latency,
            };
            if let serialport::SerialPortType::UsbPort(u) = p.port_type {
                info.vid = Some(u.vid);
                info.pid = Some(u.pid);
                info.manufacturer = u.manufacturer;
                info.product = u.product;
                info.serial_number = u.serial_number;
            }
            info
        })
        .collect())
}
