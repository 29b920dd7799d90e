//! `linarm ports`: the serial ports of this machine (`serialport::available_ports`), with the USB
//! vendor and product where the port is a USB device (a LINarm's Arduino Due shows up as
//! `2341:003d Arduino …`). On Linux the list comes from `/sys/class/tty` (no libudev needed).

use crate::json_out;
use linarm_ctl::LinarmError;
use serde_json::{json, Value};
use serialport::{SerialPortInfo, SerialPortType};
use std::process::ExitCode;

/// One port as JSON: `{"port", "type", "vid", "pid", "manufacturer", "product", "serial_number"}`
/// (`type` is `usb`, `pci`, `bluetooth` or `unknown`; the USB fields are `null` otherwise).
fn port_json(p: &SerialPortInfo) -> Value {
    match &p.port_type {
        SerialPortType::UsbPort(u) => json!({
            "port": p.port_name,
            "type": "usb",
            "vid": u.vid,
            "pid": u.pid,
            "manufacturer": u.manufacturer,
            "product": u.product,
            "serial_number": u.serial_number,
        }),
        other => json!({
            "port": p.port_name,
            "type": match other {
                SerialPortType::PciPort => "pci",
                SerialPortType::BluetoothPort => "bluetooth",
                _ => "unknown",
            },
            "vid": null,
            "pid": null,
            "manufacturer": null,
            "product": null,
            "serial_number": null,
        }),
    }
}

/// One port as a line for a terminal.
fn port_line(p: &SerialPortInfo) -> String {
    match &p.port_type {
        SerialPortType::UsbPort(u) => {
            let mut s = format!("{}  usb {:04x}:{:04x}", p.port_name, u.vid, u.pid);
            for part in [&u.manufacturer, &u.product].into_iter().flatten() {
                s.push(' ');
                s.push_str(part);
            }
            if let Some(sn) = &u.serial_number {
                s.push_str(&format!("  serial {sn}"));
            }
            s
        }
        SerialPortType::PciPort => format!("{}  pci", p.port_name),
        SerialPortType::BluetoothPort => format!("{}  bluetooth", p.port_name),
        SerialPortType::Unknown => format!("{}  unknown", p.port_name),
    }
}

/// The machine's serial ports, sorted by name.
///
/// # Errors
/// serialport's error if the system's port list cannot be read.
fn ports() -> Result<Vec<SerialPortInfo>, serialport::Error> {
    // serialport's sysfs scan panics when /sys/class/tty is missing (some containers): no ports.
    #[cfg(target_os = "linux")]
    if !std::path::Path::new("/sys/class/tty").is_dir() {
        return Ok(Vec::new());
    }
    let mut v = serialport::available_ports()?;
    v.sort_by(|a, b| a.port_name.cmp(&b.port_name));
    Ok(v)
}

/// `linarm ports [--json]`: exit 0 with the list (possibly empty), 1 when it cannot be read.
///
/// # Errors
/// None: a failure to read the list is reported on standard error with exit status 1.
pub fn cmd_ports(as_json: bool) -> Result<ExitCode, LinarmError> {
    let list = match ports() {
        Ok(l) => l,
        Err(e) => {
            errln!("linarm: cannot list the serial ports: {e}");
            return Ok(ExitCode::FAILURE);
        }
    };
    if as_json {
        json_out::print(&json!({ "ports": list.iter().map(port_json).collect::<Vec<_>>() }));
    } else if list.is_empty() {
        errln!(
            "no serial ports found (a simulator's pty is not listed: `linarm sim` prints its path)"
        );
    } else {
        for p in &list {
            outln!("{}", port_line(p));
        }
    }
    Ok(ExitCode::SUCCESS)
}
