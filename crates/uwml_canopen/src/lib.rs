//! Sans-I/O CANopen master (CiA 301 and CiA 402).
