//! The protobuf codec of the service: prost's, except that a message that does not decode is
//! INVALID_ARGUMENT (bad input, as the README promises), not prost's INTERNAL.

use std::marker::PhantomData;

use tonic::codec::{BufferSettings, Codec, DecodeBuf, Decoder};
use tonic::{Code, Status};
use tonic_prost::{ProstCodec, ProstDecoder, ProstEncoder};

/// [`ProstCodec`] with decode errors mapped to INVALID_ARGUMENT (named in `build.rs`).
#[derive(Debug, Clone)]
pub struct GuardCodec<T, U>(ProstCodec<T, U>);

impl<T, U> Default for GuardCodec<T, U> {
    fn default() -> Self {
        GuardCodec(ProstCodec::default())
    }
}

impl<T, U> Codec for GuardCodec<T, U>
where
    T: prost::Message + Send + 'static,
    U: prost::Message + Default + Send + 'static,
{
    type Encode = T;
    type Decode = U;
    type Encoder = ProstEncoder<T>;
    type Decoder = GuardDecoder<U>;

    fn encoder(&mut self) -> Self::Encoder {
        self.0.encoder()
    }

    fn decoder(&mut self) -> Self::Decoder {
        GuardDecoder(self.0.decoder(), PhantomData)
    }
}

/// Decodes with prost; a malformed message is the caller's fault.
#[derive(Debug)]
pub struct GuardDecoder<U>(ProstDecoder<U>, PhantomData<U>);

impl<U: prost::Message + Default> Decoder for GuardDecoder<U> {
    type Item = U;
    type Error = Status;

    fn decode(&mut self, buf: &mut DecodeBuf<'_>) -> Result<Option<U>, Status> {
        self.0.decode(buf).map_err(|s| match s.code() {
            Code::Internal => Status::invalid_argument(format!(
                "the request is not a valid protobuf message for this call: {}",
                s.message()
            )),
            _ => s,
        })
    }

    fn buffer_settings(&self) -> BufferSettings {
        self.0.buffer_settings()
    }
}
