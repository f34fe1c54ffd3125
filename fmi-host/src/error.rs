//! The error of every fallible function of the crate: a `thiserror` enum whose variants keep the
//! error they wrap as their `source` (the file system's, the zip reader's, the XML reader's, the
//! loader's, the FMU's), with the context of what was being done as the message.
//!
//! `{}` shows the message; `{:#}` the message and every source after it, separated by ": ", the
//! way `anyhow` shows a chain (so `format!("{e:#}")` reads the same whether or not the caller
//! wrapped the error in `anyhow::Error`).

use std::error::Error as StdError;
use std::fmt;

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// What went wrong in the FMI host.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A refused input: the message names the file, entry, variable or value and what is wrong.
    #[error("{0}")]
    Invalid(String),
    /// A file-system operation (creating, writing, renaming or resolving a path).
    #[error(fmt = with_chain)]
    Io {
        context: String,
        #[source]
        source: std::io::Error,
    },
    /// Reading or writing the zip archive.
    #[error(fmt = with_chain)]
    Zip {
        context: String,
        #[source]
        source: zip::result::ZipError,
    },
    /// A CSV table that cannot be read (e.g. not UTF-8).
    #[error(fmt = with_chain)]
    Csv {
        context: String,
        #[source]
        source: csv::Error,
    },
    /// Malformed XML (the SSD of an SSP).
    #[error(fmt = with_chain)]
    Xml {
        context: String,
        #[source]
        source: quick_xml::Error,
    },
    /// `modelDescription.xml` that does not parse.
    #[error(transparent)]
    ModelDescription(#[from] model_description::XmlError),
    /// A model description that fails the FMI 2.0 checks.
    #[error(fmt = with_chain)]
    InvalidModelDescription {
        context: String,
        #[source]
        source: model_description::ValidationError,
    },
    /// `resources/design.json` that is not a valid design point.
    #[error(fmt = with_chain)]
    DesignPoint {
        context: String,
        #[source]
        source: design_point::DesignPointError,
    },
    /// An FMU binary that cannot be loaded.
    #[error(transparent)]
    Load(#[from] crate::binary::LoadError),
    /// An FMI call the FMU did not complete.
    #[error(transparent)]
    Call(#[from] crate::binary::CallError),
    /// Any of the above, with what was being done when it happened.
    #[error(fmt = with_chain)]
    Context {
        context: String,
        #[source]
        source: Box<Error>,
    },
}

/// The context, and with `{:#}` the source chain after it.
fn with_chain<E: StdError + ?Sized>(
    context: &str,
    source: &E,
    f: &mut fmt::Formatter<'_>,
) -> fmt::Result {
    f.write_str(context)?;
    if f.alternate() {
        // `{}` of each source, as anyhow's `{:#}` does (a source's own `{:#}` would repeat it).
        write!(f, ": {source}")?;
        let mut next = source.source();
        while let Some(cause) = next {
            write!(f, ": {cause}")?;
            next = cause.source();
        }
    }
    Ok(())
}

/// An error that can be given the context of what was being done (see [`Context`]).
pub(crate) trait WithContext {
    fn with(self, context: String) -> Error;
}

impl WithContext for Error {
    fn with(self, context: String) -> Error {
        Error::Context {
            context,
            source: Box::new(self),
        }
    }
}

macro_rules! wrapped {
    ($($source:ty => $variant:ident),* $(,)?) => {$(
        impl WithContext for $source {
            fn with(self, context: String) -> Error {
                Error::$variant { context, source: self }
            }
        }
    )*};
}

wrapped! {
    std::io::Error => Io,
    zip::result::ZipError => Zip,
    csv::Error => Csv,
    model_description::ValidationError => InvalidModelDescription,
    design_point::DesignPointError => DesignPoint,
}

macro_rules! chained {
    ($($source:ty),* $(,)?) => {$(
        impl WithContext for $source {
            fn with(self, context: String) -> Error {
                Error::from(self).with(context)
            }
        }
    )*};
}

chained!(
    crate::binary::LoadError,
    crate::binary::CallError,
    model_description::XmlError
);

/// `anyhow::Context` for this crate's error: the context becomes the message, the error its
/// source.
pub(crate) trait Context<T> {
    fn context(self, context: impl Into<String>) -> Result<T>;
    fn with_context<C: Into<String>>(self, context: impl FnOnce() -> C) -> Result<T>;
}

impl<T, E: WithContext> Context<T> for std::result::Result<T, E> {
    fn context(self, context: impl Into<String>) -> Result<T> {
        self.map_err(|e| e.with(context.into()))
    }

    fn with_context<C: Into<String>>(self, context: impl FnOnce() -> C) -> Result<T> {
        self.map_err(|e| e.with(context().into()))
    }
}

/// An [`Error::Invalid`] from a format string.
macro_rules! invalid {
    ($($format:tt)*) => {
        $crate::error::Error::Invalid(format!($($format)*))
    };
}

/// Returns an [`Error::Invalid`] from a format string.
macro_rules! bail {
    ($($format:tt)*) => {
        return Err($crate::error::invalid!($($format)*))
    };
}

pub(crate) use {bail, invalid};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_source_is_kept_and_the_alternate_form_shows_the_chain() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let error = Err::<(), _>(io)
            .context("opening x.fmu")
            .context("component \"stage\"")
            .unwrap_err();
        assert_eq!(error.to_string(), "component \"stage\"");
        assert_eq!(
            format!("{error:#}"),
            "component \"stage\": opening x.fmu: no such file"
        );
        let inner = StdError::source(&error).expect("the context's source");
        let io = StdError::source(inner)
            .and_then(|e| e.downcast_ref::<std::io::Error>())
            .expect("the io::Error itself");
        assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
    }
}
