//! Round trips and bad files for every format.
