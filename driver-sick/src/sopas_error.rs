//! `sFA` error codes (SICK's CoLa error table).

/// The name of a SOPAS error code, as SICK's table gives it.
pub fn sopas_error_name(code: u16) -> &'static str {
    match code {
        0x00 => "Sopas_Ok",
        0x01 => "Sopas_Error_METHODIN_ACCESSDENIED",
        0x02 => "Sopas_Error_METHODIN_UNKNOWNINDEX",
        0x03 => "Sopas_Error_VARIABLE_UNKNOWNINDEX",
        0x04 => "Sopas_Error_LOCALCONDITIONFAILED",
        0x05 => "Sopas_Error_INVALID_DATA",
        0x06 => "Sopas_Error_UNKNOWN_ERROR",
        0x07 => "Sopas_Error_BUFFER_OVERFLOW",
        0x08 => "Sopas_Error_BUFFER_UNDERFLOW",
        0x09 => "Sopas_Error_ERROR_UNKNOWN_TYPE",
        0x0A => "Sopas_Error_VARIABLE_WRITE_ACCESSDENIED",
        0x0B => "Sopas_Error_UNKNOWN_CMD_FOR_NAMESERVER",
        0x0C => "Sopas_Error_UNKNOWN_COLA_COMMAND",
        0x0D => "Sopas_Error_METHODIN_SERVER_BUSY",
        0x0E => "Sopas_Error_FLEX_OUT_OF_BOUNDS",
        0x0F => "Sopas_Error_EVENTREG_UNKNOWNINDEX",
        0x10 => "Sopas_Error_COLA_A_VALUE_OVERFLOW",
        0x11 => "Sopas_Error_COLA_A_INVALID_CHARACTER",
        0x12 => "Sopas_Error_OSAI_NO_MESSAGE",
        0x13 => "Sopas_Error_OSAI_NO_ANSWER_MESSAGE",
        0x14 => "Sopas_Error_INTERNAL",
        0x15 => "Sopas_Error_HubAddressCorrupted",
        0x16 => "Sopas_Error_HubAddressDecoding",
        0x17 => "Sopas_Error_HubAddressAddressExceeded",
        0x18 => "Sopas_Error_HubAddressBlankExpected",
        0x19 => "Sopas_Error_AsyncMethodsAreSuppressed",
        0x1A => "Sopas_Error_ComplexArraysNotSupported",
        _ => "unknown error code",
    }
}

/// Well-known codes, for code that must react to them.
pub mod codes {
    /// The method needs a higher user level (log in first).
    pub const METHOD_ACCESS_DENIED: u16 = 0x01;
    /// No method of that name.
    pub const METHOD_UNKNOWN_INDEX: u16 = 0x02;
    /// No variable of that name.
    pub const VARIABLE_UNKNOWN_INDEX: u16 = 0x03;
    /// Value out of range.
    pub const LOCAL_CONDITION_FAILED: u16 = 0x04;
    /// More arguments than the command takes.
    pub const BUFFER_OVERFLOW: u16 = 0x07;
    /// The arguments end before the command's last one.
    pub const BUFFER_UNDERFLOW: u16 = 0x08;
    /// Not a command the device knows how to parse.
    pub const UNKNOWN_COLA_COMMAND: u16 = 0x0C;
    /// A CoLa A number too large for its field.
    pub const COLA_A_VALUE_OVERFLOW: u16 = 0x10;
    /// A CoLa A token that is not a number where one is needed.
    pub const COLA_A_INVALID_CHARACTER: u16 = 0x11;
    /// The variable needs a higher user level.
    pub const VARIABLE_WRITE_ACCESS_DENIED: u16 = 0x0A;
    /// No event of that name.
    pub const EVENT_UNKNOWN_INDEX: u16 = 0x0F;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_in_the_table_has_its_own_name() {
        let names: Vec<&str> = (0..=0x1A).map(sopas_error_name).collect();
        assert!(
            names[1..].iter().all(|n| n.starts_with("Sopas_Error_")),
            "{names:?}"
        );
        let mut distinct = names.clone();
        distinct.sort();
        distinct.dedup();
        assert_eq!(distinct.len(), 0x1B, "a name repeats");
        // The ones the recordings hold, and both ends of the table.
        assert_eq!(sopas_error_name(0x00), "Sopas_Ok");
        assert_eq!(sopas_error_name(0x04), "Sopas_Error_LOCALCONDITIONFAILED");
        assert_eq!(sopas_error_name(0x0F), "Sopas_Error_EVENTREG_UNKNOWNINDEX");
        assert_eq!(
            sopas_error_name(0x1A),
            "Sopas_Error_ComplexArraysNotSupported"
        );
        assert_eq!(sopas_error_name(0x1B), "unknown error code");
        assert_eq!(sopas_error_name(u16::MAX), "unknown error code");
    }
}
