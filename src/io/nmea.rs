//! nmea reader. Filled by the accuracy issue.
