// The product's decoders, compiled in from src/sensor (they need nothing else of the crate).
#[allow(dead_code)]
#[path = "../../src/sensor/framing.rs"]
pub mod framing;

#[allow(dead_code)]
#[path = "../../src/sensor/decode.rs"]
pub mod decode;

#[allow(dead_code)]
#[path = "../../src/sensor/fix.rs"]
pub mod fix;
